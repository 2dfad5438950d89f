#pragma once
/// \file objects.hpp
/// Object segmentation metrics against mOSD ground truth (objects: labels >= 20 merged by L/10;
/// the table is not an object; predicted label 0 is "no object").
///  - The seed's metric (Richtsfeld §4.9): every ground-truth object takes its best-overlapping
///    predicted segment; tp = overlap, fp = rest of that segment, fn = rest of the object;
///    pixel-weighted precision Σtp / Σ(tp + fp) and recall Σtp / Σ(tp + fn).
///  - Spurious objects: predicted objects of at least min_object_pixels that are no ground-truth
///    object's best match (a piece of the table or the wall, a fragment). The seed metric charges
///    them nothing; precision_with_spurious() adds their pixels to the false positives.
///  - Unseen-object-segmentation metrics (Xie et al., CoRL 2020): Hungarian matching of objects to
///    segments on the F-measure; overlap P/R/F, boundary P/R/F (boundary pixels within a
///    tolerance), and the share of objects with F >= 0.75. These are averaged over frames.
/// Pixels labelled kUnscoredLabel (no valid depth; eval/ground_truth.hpp) count in no metric.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "gestalt/core/error.hpp"
#include "gestalt/core/image.hpp"
#include "gestalt/eval/presegmentation.hpp"

namespace gestalt {

namespace detail {
/// Maximum-weight assignment (Hungarian / Kuhn–Munkres, O(n³)) on a rows × cols matrix of
/// weights; returns for every row the matched column or −1.
inline std::vector<int> hungarian_max(const std::vector<std::vector<double>>& w, std::size_t cols) {
  const std::size_t rows = w.size(), n = std::max(rows, cols);
  if (n == 0) return {};
  // Minimise cost = max − w on a square padded matrix (1-based potentials, as in the classic
  // shortest augmenting path formulation).
  double maxw = 0;
  for (const auto& r : w)
    for (double x : r) maxw = std::max(maxw, x);
  auto cost = [&](std::size_t i, std::size_t j) { return (i < rows && j < cols) ? maxw - w[i][j] : maxw; };
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0), v(n + 1, 0);
  std::vector<std::size_t> p(n + 1, 0), way(n + 1, 0);
  for (std::size_t i = 1; i <= n; ++i) {
    p[0] = i;
    std::size_t j0 = 0;
    std::vector<double> minv(n + 1, inf);
    std::vector<char> used(n + 1, 0);
    do {
      used[j0] = 1;
      const std::size_t i0 = p[j0];
      double delta = inf;
      std::size_t j1 = 0;
      for (std::size_t j = 1; j <= n; ++j) {
        if (used[j]) continue;
        const double cur = cost(i0 - 1, j - 1) - u[i0] - v[j];
        if (cur < minv[j]) { minv[j] = cur; way[j] = j0; }
        if (minv[j] < delta) { delta = minv[j]; j1 = j; }
      }
      for (std::size_t j = 0; j <= n; ++j) {
        if (used[j]) { u[p[j]] += delta; v[j] -= delta; }
        else minv[j] -= delta;
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const std::size_t j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0);
  }
  std::vector<int> match(rows, -1);
  for (std::size_t j = 1; j <= n; ++j)
    if (p[j] >= 1 && p[j] - 1 < rows && j - 1 < cols) match[p[j] - 1] = int(j - 1);
  return match;
}

/// Pixels of label l whose 4-neighbour has another label (image borders count as boundaries).
inline void boundary_mask(const std::vector<int>& lab, int W, int H, std::vector<std::uint8_t>& out) {
  out.assign(lab.size(), 0);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const std::size_t i = std::size_t(v) * std::size_t(W) + std::size_t(u);
      if (lab[i] < 0) continue;
      const bool edge = u == 0 || v == 0 || u + 1 == W || v + 1 == H || lab[i - 1] != lab[i] || lab[i + 1] != lab[i] ||
                        lab[i - std::size_t(W)] != lab[i] || lab[i + std::size_t(W)] != lab[i];
      out[i] = edge;
    }
}
}  // namespace detail

/// Metrics of one frame or accumulated over many.
struct ObjectScores {
  // Seed metric (pixel sums).
  double tp = 0;  ///< each object's pixels in its best-overlapping segment (thesis §4.8)
  double fp = 0;  ///< those segments' pixels outside the object
  double fn = 0;  ///< each object's pixels outside its best-overlapping segment
  // Unseen-object metrics (sums of per-frame values; divide by frames).
  double overlap_p = 0;    ///< sum over frames of the overlap precision (Hungarian-matched pixels / predicted pixels)
  double overlap_r = 0;    ///< ...overlap recall (matched pixels / object pixels)
  double overlap_f = 0;    ///< ...overlap F
  double boundary_p = 0;   ///< ...boundary precision of the matched pairs
  double boundary_r = 0;   ///< ...boundary recall
  double boundary_f = 0;   ///< ...boundary F
  double objects = 0;      ///< ground-truth objects
  double objects_f75 = 0;  ///< of them, those with overlap F ≥ 0.75
  ///@{
  double predicted = 0, spurious = 0, spurious_pixels = 0;  ///< predicted objects, of them spurious, and their pixels
  ///@}
  double fragments = 0;  ///< spurious objects lying mostly on one ground-truth object (over-segmentation, not background)
  std::size_t frames = 0;  ///< frames summed

  double precision() const { return tp + fp > 0 ? tp / (tp + fp) : 0.0; }  ///< tp / (tp + fp)
  double recall() const { return tp + fn > 0 ? tp / (tp + fn) : 0.0; }     ///< tp / (tp + fn)
  /// Precision with the spurious objects' pixels as false positives too.
  double precision_with_spurious() const { return tp + fp + spurious_pixels > 0 ? tp / (tp + fp + spurious_pixels) : 0.0; }
  /// A per-frame sum (overlap_f, ...) as its mean over the frames.
  double mean(double sum) const { return frames ? sum / double(frames) : 0.0; }
  /// objects_f75 / objects.
  double share_f75() const { return objects > 0 ? objects_f75 / objects : 0.0; }
  /// Adds o's sums and counts: the scores of several frames.
  ObjectScores& operator+=(const ObjectScores& o) {
    tp += o.tp; fp += o.fp; fn += o.fn;
    overlap_p += o.overlap_p; overlap_r += o.overlap_r; overlap_f += o.overlap_f;
    boundary_p += o.boundary_p; boundary_r += o.boundary_r; boundary_f += o.boundary_f;
    objects += o.objects; objects_f75 += o.objects_f75; frames += o.frames;
    predicted += o.predicted;
    spurious += o.spurious;
    spurious_pixels += o.spurious_pixels;
    fragments += o.fragments;
    return *this;
  }
};

/// The smallest predicted object that counts as spurious when it matches nothing: the smallest
/// object the Segmenter reports (Segmenter::Params::min_object_pixels), so that every object a
/// user receives is scored.
inline constexpr std::size_t kMinScoredObjectPixels = 100;

/// One ground-truth object's best-overlapping prediction in the seed's metric: the points of
/// Fig. 4.13 of the thesis (precision against recall, one per object).
struct ObjectMatch {
  std::uint32_t object = 0;  ///< ground-truth object id (gt_object_id)
  std::uint32_t label = 0;   ///< the predicted label overlapping it most (0: none)
  double pixels = 0;         ///< the object's scored pixels
  double precision = 0;      ///< overlap / predicted segment's pixels
  double recall = 0;         ///< overlap / object's pixels
};

/// Scores predicted object labels (0 none, 1..n objects) against mOSD labels of the same size
/// (pass scored_labels(frame) so that points without depth are left out).
/// boundary_tolerance: pixels within which a boundary pixel counts as matched;
/// min_object_pixels: the smallest predicted object that can be spurious; per_object, when given,
/// receives each ground-truth object's match, in order of first appearance.
inline ObjectScores score_objects(const LabelImage& pred, const LabelImage& gt, int boundary_tolerance = 2,
                                  std::size_t min_object_pixels = kMinScoredObjectPixels, std::vector<ObjectMatch>* per_object = nullptr) {
  detail::require(pred.width() == gt.width() && pred.height() == gt.height(), "score_objects: prediction and ground truth differ in size");
  const int W = gt.width(), H = gt.height();
  // Dense ids: ground-truth objects 0..G-1, predictions 0..P-1.
  std::vector<int> gid(gt.size(), -1), pid(pred.size(), -1);
  std::vector<std::uint32_t> gmap, pmap;
  auto dense = [](std::uint32_t key, std::vector<std::uint32_t>& map) {
    for (std::size_t k = 0; k < map.size(); ++k)
      if (map[k] == key) return int(k);
    map.push_back(key);
    return int(map.size() - 1);
  };
  for (std::size_t i = 0; i < gt.size(); ++i) {
    if (gt[i] == kUnscoredLabel) continue;
    const std::uint32_t g = gt_object_id(gt[i]);
    if (g >= 2) gid[i] = dense(g, gmap);
    if (pred[i] > 0) pid[i] = dense(pred[i], pmap);
  }
  const std::size_t G = gmap.size(), P = pmap.size();
  std::vector<std::vector<double>> inter(G, std::vector<double>(P, 0.0));
  std::vector<double> gsize(G, 0.0), psize(P, 0.0);
  for (std::size_t i = 0; i < gt.size(); ++i) {
    if (gid[i] >= 0) gsize[std::size_t(gid[i])] += 1;
    if (pid[i] >= 0) psize[std::size_t(pid[i])] += 1;
    if (gid[i] >= 0 && pid[i] >= 0) inter[std::size_t(gid[i])][std::size_t(pid[i])] += 1;
  }
  ObjectScores s;
  s.frames = 1;
  s.objects = double(G);
  s.predicted = double(P);
  std::vector<char> best_match(P, 0);
  if (per_object) per_object->clear();
  for (std::size_t g = 0; g < G; ++g) {
    std::size_t best = 0;
    double bo = -1;
    for (std::size_t p = 0; p < P; ++p)
      if (inter[g][p] > bo) { bo = inter[g][p]; best = p; }
    if (per_object) {
      const bool hit = P > 0 && bo > 0;
      per_object->push_back({gmap[g], hit ? pmap[best] : 0u, gsize[g], hit ? bo / psize[best] : 0.0, hit ? bo / gsize[g] : 0.0});
    }
    if (P == 0 || bo <= 0) {
      s.fn += gsize[g];
      continue;
    }
    best_match[best] = 1;
    s.tp += bo;
    s.fp += psize[best] - bo;
    s.fn += gsize[g] - bo;
  }
  for (std::size_t p = 0; p < P; ++p)
    if (!best_match[p] && psize[p] >= double(min_object_pixels)) {
      s.spurious += 1;
      s.spurious_pixels += psize[p];
      double most = 0;
      for (std::size_t g = 0; g < G; ++g) most = std::max(most, inter[g][p]);
      if (2 * most > psize[p]) s.fragments += 1;
    }
  // Hungarian on F.
  std::vector<std::vector<double>> F(G, std::vector<double>(P, 0.0));
  for (std::size_t g = 0; g < G; ++g)
    for (std::size_t p = 0; p < P; ++p) {
      const double pr = psize[p] > 0 ? inter[g][p] / psize[p] : 0, rc = gsize[g] > 0 ? inter[g][p] / gsize[g] : 0;
      F[g][p] = pr + rc > 0 ? 2 * pr * rc / (pr + rc) : 0;
    }
  const auto match = detail::hungarian_max(F, P);
  double matched = 0, total_p = 0, total_g = 0;
  for (double x : psize) total_p += x;
  for (double x : gsize) total_g += x;
  for (std::size_t g = 0; g < G; ++g) {
    if (match.empty() || match[g] < 0) continue;
    matched += inter[g][std::size_t(match[g])];
    if (F[g][std::size_t(match[g])] >= 0.75) s.objects_f75 += 1;
  }
  auto fmeasure = [](double p, double r) { return p + r > 0 ? 2 * p * r / (p + r) : 0.0; };
  // Conventions for empty cases: nothing to find and nothing found is perfect.
  const double op = total_p > 0 ? matched / total_p : (G == 0 ? 1.0 : 0.0);
  const double orc = total_g > 0 ? matched / total_g : 1.0;
  s.overlap_p = op;
  s.overlap_r = orc;
  s.overlap_f = fmeasure(op, orc);
  // Boundaries: matched pairs only, a boundary pixel counts when the other boundary is within tol.
  std::vector<std::uint8_t> gb, pb;
  detail::boundary_mask(gid, W, H, gb);
  detail::boundary_mask(pid, W, H, pb);
  double bp_hit = 0, bp_all = 0, br_hit = 0, br_all = 0;
  const int t = std::max(0, boundary_tolerance);
  auto near = [&](const std::vector<std::uint8_t>& mask, const std::vector<int>& lab, int want, int u, int v) {
    for (int dv = -t; dv <= t; ++dv)
      for (int du = -t; du <= t; ++du) {
        const int x = u + du, y = v + dv;
        if (x < 0 || y < 0 || x >= W || y >= H) continue;
        const std::size_t j = std::size_t(y) * std::size_t(W) + std::size_t(x);
        if (mask[j] && lab[j] == want) return true;
      }
    return false;
  };
  std::vector<int> g_of_p(P, -1);
  for (std::size_t g = 0; g < G; ++g)
    if (!match.empty() && match[g] >= 0) g_of_p[std::size_t(match[g])] = int(g);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const std::size_t i = std::size_t(v) * std::size_t(W) + std::size_t(u);
      if (pb[i]) {
        bp_all += 1;
        const int g = g_of_p[std::size_t(pid[i])];
        if (g >= 0 && near(gb, gid, g, u, v)) bp_hit += 1;
      }
      if (gb[i]) {
        br_all += 1;
        const int p = match.empty() ? -1 : match[std::size_t(gid[i])];
        if (p >= 0 && near(pb, pid, p, u, v)) br_hit += 1;
      }
    }
  s.boundary_p = bp_all > 0 ? bp_hit / bp_all : (G == 0 ? 1.0 : 0.0);
  s.boundary_r = br_all > 0 ? br_hit / br_all : 1.0;
  s.boundary_f = fmeasure(s.boundary_p, s.boundary_r);
  return s;
}

}  // namespace gestalt
