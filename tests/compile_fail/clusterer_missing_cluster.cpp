// A Clusterer without cluster() must fail to compile with a message naming the missing member.
// expect: needs `void cluster\(const RgbdFrame&, const NormalMap&, PatchMap&\) const`
#include "gestalt/signal/normals_clustering.hpp"

struct NotAClusterer {
  struct Params {};
  Params params;
};

static_assert(gestalt::check_clusterer<NotAClusterer>());
int main() { return 0; }
