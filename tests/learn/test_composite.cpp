#include <algorithm>
#include <cmath>
#include <limits>

#include "gestalt/io/pcd.hpp"
#include "gestalt/learn/composite.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
std::vector<Eigen::Vector3d> points_of(const LabeledFrame& lf, std::uint32_t id) {
  std::vector<Eigen::Vector3d> out;
  for (std::size_t i = 0; i < lf.labels.size(); ++i)
    if (gt_object_id(lf.labels[i]) == id && lf.frame.valid(i)) out.push_back(lf.frame.point(i).cast<double>());
  return out;
}

double min_distance(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& p : a)
    for (const auto& q : b) best = std::min(best, (p - q).squaredNorm());
  return std::sqrt(best);
}

/// What every composite must have: the object is there, every point lies on its pixel's ray, and
/// nothing else changed.
void check_rendered(const LabeledFrame& dst, const PasteResult& r) {
  const LabeledFrame& out = r.frame;
  REQUIRE(out.frame.width() == dst.frame.width());
  REQUIRE(out.labels.size() == dst.labels.size());
  const auto pasted = points_of(out, r.object_id);
  CHECK(pasted.size() >= 300);
  // Every valid point lies on the ray of its pixel (organized-cloud invariant).
  double worst_px = 0;
  for (int v = 0; v < out.frame.height(); ++v)
    for (int u = 0; u < out.frame.width(); ++u) {
      if (!out.frame.valid(u, v)) continue;
      const Eigen::Vector2d px = out.frame.intrinsics.project(out.frame.point(u, v).cast<double>());
      worst_px = std::max({worst_px, std::abs(px.x() - u), std::abs(px.y() - v)});
    }
  CHECK(worst_px < 0.02);
  // Pixels without the pasted label are dst's, unchanged.
  std::size_t changed = 0;
  for (std::size_t i = 0; i < out.labels.size(); ++i) {
    if (gt_object_id(out.labels[i]) == r.object_id) continue;
    if (out.labels[i] != dst.labels[i] || out.frame.valid(i) != dst.frame.valid(i) ||
        (dst.frame.valid(i) && out.frame.point(i) != dst.frame.point(i)))
      ++changed;
  }
  CHECK(changed == 0);
}

/// A paste_object() composite: rendered as above, stands on the table and touches the object it
/// was slid against.
void check_composite(const LabeledFrame& dst, const PasteResult& r) {
  check_rendered(dst, r);
  const LabeledFrame& out = r.frame;
  const auto pasted = points_of(out, r.object_id);
  // Stands on the table: its lowest points lie on dst's table plane.
  const auto table = fit_table_plane(dst);
  REQUIRE(table);
  double lowest = std::numeric_limits<double>::infinity();
  for (const auto& p : pasted) lowest = std::min(lowest, table->distance(p));
  CHECK(std::abs(lowest) < 0.01);
  // Touches the object it met (within the gap, the contact-test sampling and the pixel spacing).
  const auto target = points_of(out, r.touching);
  REQUIRE(!target.empty());
  CHECK(min_distance(pasted, target) < 0.015);
}
}  // namespace

TEST_CASE("composite: the table plane of a synthetic scene is its table top", "[learn][composite]") {
  const SynthScene s = make_synth_scene(3);
  const LabeledFrame lf = render_synth_scene(s, 3);
  const auto t = fit_table_plane(lf);
  REQUIRE(t);
  // World z = 0 is the table top; its normal in camera coordinates is R_wc^T e_z.
  const Eigen::Vector3d n_cam = s.R_wc.transpose() * Eigen::Vector3d::UnitZ();
  CHECK(std::abs(t->normal.dot(n_cam)) > 0.999);
  CHECK(t->normal.dot(-t->foot()) > 0);  // towards the camera
  CHECK(t->rms < 0.005);
  LabeledFrame none;
  none.frame = lf.frame;
  CHECK_FALSE(fit_table_plane(none));
}

TEST_CASE("composite: an object of one synthetic scene pasted into another touches an object and stands on the table",
          "[learn][composite]") {
  int made = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    const LabeledFrame dst = synth_frame(seed), src = synth_frame(seed + 100);
    const auto objects = pasteable_objects(src);
    for (std::uint32_t o : objects) {
      INFO("seed " << seed << " object " << o);
      const auto r = paste_object(dst, src, o, seed);
      if (!r) continue;
      ++made;
      std::uint32_t max_id = 0;
      for (std::size_t i = 0; i < dst.labels.size(); ++i) max_id = std::max(max_id, gt_object_id(dst.labels[i]));
      CHECK(r->object_id == max_id + 1);
      CHECK(r->touching >= 2);
      check_composite(dst, *r);
      // Deterministic for a seed.
      const auto again = paste_object(dst, src, o, seed);
      REQUIRE(again);
      CHECK(std::equal(r->frame.labels.data(), r->frame.labels.data() + r->frame.labels.size(), again->frame.labels.data()));
    }
  }
  CHECK(made >= 3);
}

TEST_CASE("composite: bad input is rejected", "[learn][composite]") {
  const LabeledFrame a = synth_frame(1), b = synth_frame(2);
  CHECK_THROWS_AS(paste_object(a, b, 1, 0), InvalidArgument);  // the table is not an object
  LabeledFrame unlabeled;
  unlabeled.frame = a.frame;
  CHECK_THROWS_AS(paste_object(unlabeled, b, 2, 0), InvalidArgument);
  PasteParams p;
  p.gap = 0;
  CHECK_THROWS_AS(paste_object(a, b, 2, 0, p), InvalidArgument);
  // An object id the source does not have gives no composite, not a crash.
  CHECK_FALSE(paste_object(a, b, 99, 0));
  CHECK(pasteable_objects(unlabeled).empty());
}

TEST_CASE("composite: an mOSD object pasted into another mOSD scene", "[learn][composite][dataset]") {
  const auto d = test::data_file("mOSD/learn/learn3.pcd");
  const auto s = test::data_file("mOSD/learn/learn40.pcd");
  if (!d || !s) return;
  const LabeledFrame dst = read_pcd_frame(*d), src = read_pcd_frame(*s);
  const auto objects = pasteable_objects(src);
  REQUIRE(objects.size() >= 2);  // learn40: three cylinders standing free on the table
  int made = 0;
  for (std::uint32_t o : objects) {
    const auto r = paste_object(dst, src, o, 7);
    if (!r) continue;
    ++made;
    check_composite(dst, *r);
  }
  CHECK(made >= 2);
}

TEST_CASE("composite: an mOSD object placed in front of another cuts it in two", "[learn][composite][dataset]") {
  const auto d = test::data_file("mOSD/learn/learn3.pcd");
  const auto s = test::data_file("mOSD/learn/learn40.pcd");
  if (!d || !s) return;
  const LabeledFrame dst = read_pcd_frame(*d), src = read_pcd_frame(*s);
  int made = 0;
  for (std::uint32_t o : pasteable_objects(src))
    for (std::uint64_t seed = 0; seed < 4; ++seed) {
      INFO("object " << o << " seed " << seed);
      const auto r = occlude_object(dst, src, o, seed);
      if (!r) continue;
      ++made;
      check_rendered(dst, *r);
      REQUIRE(r->occluded >= 2);
      CHECK(r->touching == 0);
      // The target was one piece and is two now, both of at least min_piece_pixels.
      CHECK(gestalt::detail::object_pieces(dst, r->occluded).size() == 1);
      const auto pieces = gestalt::detail::object_pieces(r->frame, r->occluded);
      REQUIRE(pieces.size() >= 2);
      CHECK(pieces[1] >= OccludeParams{}.min_piece_pixels);
      // The occluder is in front of the target wherever it hides it.
      std::size_t hidden = 0, nearer = 0;
      for (std::size_t i = 0; i < dst.labels.size(); ++i)
        if (gt_object_id(dst.labels[i]) == r->occluded && gt_object_id(r->frame.labels[i]) == r->object_id) {
          ++hidden;
          nearer += r->frame.frame.point(i).z() < dst.frame.point(i).z();
        }
      CHECK(hidden > 100);
      CHECK(nearer == hidden);
      // The occluder is solid: no target pixel shows through a hole in it (one with 6 or more
      // of its 8 neighbours the occluder's), as it would if it were drawn a point per pixel.
      const int W = r->frame.frame.width(), H = r->frame.frame.height();
      std::size_t holes = 0;
      for (int v = 1; v < H - 1; ++v)
        for (int u = 1; u < W - 1; ++u) {
          if (gt_object_id(r->frame.labels(u, v)) != r->occluded) continue;
          int around = 0;
          for (int dv = -1; dv <= 1; ++dv)
            for (int du = -1; du <= 1; ++du) around += gt_object_id(r->frame.labels(u + du, v + dv)) == r->object_id;
          holes += around >= 6;
        }
      CHECK(holes == 0);
      const auto again = occlude_object(dst, src, o, seed);
      REQUIRE(again);
      CHECK(std::equal(r->frame.labels.data(), r->frame.labels.data() + r->frame.labels.size(), again->frame.labels.data()));
    }
  CHECK(made >= 1);
}

TEST_CASE("composite: occlude_object rejects bad input like paste_object", "[learn][composite]") {
  const LabeledFrame a = synth_frame(1), b = synth_frame(2);
  CHECK_THROWS_AS(occlude_object(a, b, 1, 0), InvalidArgument);
  OccludeParams o;
  o.lift_step = 0;
  CHECK_THROWS_AS(occlude_object(a, b, 2, 0, {}, o), InvalidArgument);
  o = {};
  o.max_gap = o.min_gap / 2;
  CHECK_THROWS_AS(occlude_object(a, b, 2, 0, {}, o), InvalidArgument);
  CHECK_FALSE(occlude_object(a, b, 99, 0));
}
