#include <catch2/catch.hpp>

#include "gestalt/grouping2d/edge_chains.hpp"

using namespace gestalt;
using namespace gestalt::grouping2d;

TEST_CASE("edge chains: an open curve comes out whole and ordered", "[grouping2d]") {
  Image<std::uint8_t> e(50, 20, 0);
  for (int u = 5; u < 45; ++u) e(u, 10 + (u > 25 ? 1 : 0)) = 1;
  const auto chains = link_edge_chains(e, 5);
  REQUIRE(chains.size() == 1);
  const auto& P = chains[0].points;
  REQUIRE(P.size() == 40);
  CHECK_FALSE(chains[0].closed);
  for (std::size_t i = 1; i < P.size(); ++i) {
    CHECK(std::abs(P[i].x() - P[i - 1].x()) <= 1);
    CHECK(std::abs(P[i].y() - P[i - 1].y()) <= 1);
  }
  CHECK(std::min(P.front().x(), P.back().x()) == 5);
  CHECK(std::max(P.front().x(), P.back().x()) == 44);
}

TEST_CASE("edge chains: a loop is closed, short pieces are dropped", "[grouping2d]") {
  Image<std::uint8_t> e(40, 40, 0);
  for (int k = 10; k <= 30; ++k) e(k, 10) = e(k, 30) = e(10, k) = e(30, k) = 1;
  e(2, 2) = e(3, 2) = 1;  // a two-pixel speck
  const auto chains = link_edge_chains(e, 8);
  REQUIRE(chains.size() == 1);
  CHECK(chains[0].closed);
  CHECK(chains[0].points.size() == 80);
}

TEST_CASE("edge chains: empty and tiny images give nothing", "[grouping2d]") {
  CHECK(link_edge_chains(Image<std::uint8_t>(), 2).empty());
  CHECK(link_edge_chains(Image<std::uint8_t>(1, 1, 1), 2).empty());
}
