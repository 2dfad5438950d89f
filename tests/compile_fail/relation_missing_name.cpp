// A relation without `name` must fail to compile with a message naming what is missing.
// expect: Relation: needs `static constexpr const char\* name`
#include "gestalt/structural/relation_set.hpp"

struct NoName {
  static constexpr unsigned needs = 0;
  double operator()(const gestalt::RelationContext&, const gestalt::PatchGraph::Edge&) const { return 0; }
};

int main() {
  gestalt::RelationSet<NoName> set;
  (void)set;
  return 0;
}
