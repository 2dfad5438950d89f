#include "gestalt/partition/partition.hpp"
#include "test_util.hpp"

using namespace gestalt;

static_assert(check_partitioner<FelzenszwalbPartitioner>());
static_assert(check_partitioner<ThresholdPartitioner>());

TEMPLATE_TEST_CASE("partitioner conformance", "[partition]", FelzenszwalbPartitioner, ThresholdPartitioner) {
  TestType p;
  std::vector<int> labels;
  SECTION("two tight groups joined by a weak edge") {
    // 0-1-2 and 3-4 are confident same-object pairs; 2-3 is a confident different-object pair.
    const std::vector<WeightedEdge> e = {{0, 1, 0.05}, {1, 2, 0.1}, {0, 2, 0.08}, {3, 4, 0.02}, {2, 3, 0.95}};
    p.partition(5, e, {}, labels);
    REQUIRE(labels.size() == 5);
    CHECK(labels[0] == labels[1]);
    CHECK(labels[1] == labels[2]);
    CHECK(labels[3] == labels[4]);
    CHECK(labels[0] != labels[3]);
    CHECK(*std::max_element(labels.begin(), labels.end()) == 1);  // dense ids
  }
  SECTION("no confident edges: singletons") {
    p.partition(3, {{0, 1, 0.9}, {1, 2, 0.99}}, {}, labels);
    CHECK(labels == std::vector<int>{0, 1, 2});
  }
  SECTION("empty graph") {
    p.partition(0, {}, {}, labels);
    CHECK(labels.empty());
    p.partition(2, {}, {}, labels);
    CHECK(labels == std::vector<int>{0, 1});
  }
  SECTION("bad edges are rejected") {
    CHECK_THROWS_AS(p.partition(2, {{0, 5, 0.1}}, {}, labels), InvalidArgument);
    CHECK_THROWS_AS(p.partition(2, {{0, 1, 1.5}}, {}, labels), InvalidArgument);
    CHECK_THROWS_AS(p.partition(2, {{0, 1, std::nan("")}}, {}, labels), InvalidArgument);
    CHECK_THROWS_AS(p.partition(2, {}, {1.0}, labels), InvalidArgument);
  }
}

TEST_CASE("felzenszwalb: the threshold k/|C| shrinks as components grow", "[partition]") {
  // A chain of edges of weight 0.4: singletons merge (0.4 <= 0 + 0.5/1), but once components
  // hold several patches, 0.4 > Int + 0.5/|C| may stop further merging only if Int is small;
  // here Int becomes 0.4 so merging continues: the whole chain is one component.
  FelzenszwalbPartitioner fh;
  std::vector<int> labels;
  fh.partition(4, {{0, 1, 0.4}, {1, 2, 0.4}, {2, 3, 0.4}}, {}, labels);
  CHECK(labels == std::vector<int>{0, 0, 0, 0});
  // A weaker bridge between two pairs: 0.1 inside, 0.45 across. τ(pair) = 0.25, Int = 0.1.
  fh.partition(4, {{0, 1, 0.1}, {2, 3, 0.1}, {1, 2, 0.45}}, {}, labels);
  CHECK(labels[1] != labels[2]);
  fh.params.k = 2.0;  // a larger k merges more
  fh.partition(4, {{0, 1, 0.1}, {2, 3, 0.1}, {1, 2, 0.45}}, {}, labels);
  CHECK(labels[1] == labels[2]);
  // Measured in pixels, k = 0.5 is negligible against patch sizes: only Int matters.
  fh.params.k = 0.5;
  fh.params.size = FelzenszwalbPartitioner::SizeMeasure::pixels;
  fh.partition(2, {{0, 1, 0.2}}, {1000, 1000}, labels);
  CHECK(labels[0] != labels[1]);
  CHECK_THROWS_AS(fh.partition(2, {{0, 1, 0.2}}, {}, labels), InvalidArgument);
}
