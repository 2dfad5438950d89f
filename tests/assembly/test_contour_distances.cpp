// The vector blocks of contour distances (assembly/detail/contour_distances.hpp) against plain
// loops: the same smallest distances bit for bit, for any number of points and any range of rows,
// and the first point at a distance.
#include <algorithm>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Core>

#include "gestalt/assembly/detail/contour_distances.hpp"
#include "test_util.hpp"

using namespace gestalt;
using detail::ContourColumns;
using detail::ContourColumnStore;

namespace {
/// ((dx² + dy²) + dz²), each product rounded on its own (volatile keeps a build that contracts
/// from fusing them): the distance the kernels compute.
float plain_d2(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  const float dx = a.x() - b.x(), dy = a.y() - b.y(), dz = a.z() - b.z();
  volatile float x2 = dx * dx, y2 = dy * dy, z2 = dz * dz;
  volatile float s = x2 + y2;
  return s + z2;
}

/// n points on a coarse grid (so that equal distances occur), with some repeated.
std::vector<Eigen::Vector3f> grid_points(std::size_t n, std::mt19937& rng) {
  std::uniform_int_distribution<int> c(-4, 4);
  std::vector<Eigen::Vector3f> p;
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 2 && i % 5 == 0) {
      p.push_back(p[i / 2]);
      continue;
    }
    p.emplace_back(0.01f * float(c(rng)), 0.01f * float(c(rng)), 1.f + 0.005f * float(c(rng)));
  }
  return p;
}
}  // namespace

TEST_CASE("contour distances: every row's and column's smallest squared distance is the plain loops', for any sizes and row ranges", "[assembly]") {
  std::mt19937 rng(7);
  for (std::size_t na : {1u, 2u, 3u, 4u, 5u, 7u, 8u, 9u, 17u, 33u})
    for (std::size_t nb : {1u, 2u, 15u, 16u, 17u, 31u, 40u}) {
      const auto pa = grid_points(na, rng), pb = grid_points(nb, rng);
      ContourColumnStore store;
      store.add(na, [&](std::size_t i) -> const Eigen::Vector3f& { return pa[i]; });
      store.add(nb, [&](std::size_t i) -> const Eigen::Vector3f& { return pb[i]; });
      const ContourColumns A = store.columns(0), B = store.columns(1);
      REQUIRE(B.padded % detail::kContourLanes == 0);
      REQUIRE(B.padded >= nb);
      // All rows at once, and the rows in two ranges (the second from an odd row): the same.
      for (const std::size_t split : {std::size_t(0), na / 2 + (na > 2 ? 1 : 0)}) {
        std::vector<float> row(na, -1.f), col(B.padded, std::numeric_limits<float>::infinity());
        if (split > 0) detail::contour_minima(A, 0, split, B, row.data(), col.data());
        detail::contour_minima(A, split, na, B, row.data(), col.data());
        for (std::size_t i = 0; i < na; ++i) {
          float m = std::numeric_limits<float>::infinity();
          for (std::size_t j = 0; j < nb; ++j) m = std::min(m, plain_d2(pa[i], pb[j]));
          CHECK(row[i] == m);
          // The first point of B at that distance, by the kernel and by the plain loop.
          std::size_t first = nb;
          for (std::size_t j = 0; j < nb && first == nb; ++j)
            if (plain_d2(pa[i], pb[j]) == m) first = j;
          CHECK(detail::contour_first_at(pa[i].x(), pa[i].y(), pa[i].z(), B, m) == first);
          CHECK(detail::contour_nearest(pa[i].x(), pa[i].y(), pa[i].z(), B).first == first);
          CHECK(detail::contour_first_at(pa[i].x(), pa[i].y(), pa[i].z(), B, m + 1.f) == nb);  // no point at that distance
        }
        for (std::size_t j = 0; j < nb; ++j) {
          float m = std::numeric_limits<float>::infinity();
          for (std::size_t i = 0; i < na; ++i) m = std::min(m, plain_d2(pa[i], pb[j]));
          CHECK(col[j] == m);
        }
      }
    }
}

TEST_CASE("contour distances: the points near a box are those whose gap to it is below the bound, in order", "[assembly]") {
  std::mt19937 rng(11);
  const auto p = grid_points(45, rng);
  ContourColumnStore store;
  store.add(p.size(), [&](std::size_t i) -> const Eigen::Vector3f& { return p[i]; });
  const ContourColumns P = store.columns(0);
  const float lo[3] = {-0.01f, -0.02f, 0.99f}, hi[3] = {0.0f, 0.01f, 1.0f};
  for (const float r2 : {0.f, 1e-4f, 4e-4f, 1.f}) {
    std::vector<std::uint32_t> got(P.padded);
    got.resize(detail::contour_near_box(P, lo, hi, r2, got.data()));
    std::vector<std::uint32_t> want;
    for (std::size_t i = 0; i < p.size(); ++i) {
      Eigen::Vector3f g;
      for (int d = 0; d < 3; ++d) g[d] = std::max({lo[d] - p[i][d], p[i][d] - hi[d], 0.f});
      if (plain_d2(g, Eigen::Vector3f::Zero()) < r2) want.push_back(std::uint32_t(i));
    }
    CHECK(got == want);
  }
  // The padding past the last point is never near anything.
  std::vector<std::uint32_t> all(P.padded);
  const float big_lo[3] = {-1e30f, -1e30f, -1e30f}, big_hi[3] = {1e30f, 1e30f, 1e30f};
  CHECK(detail::contour_near_box(P, big_lo, big_hi, 1.f, all.data()) == p.size());
}
