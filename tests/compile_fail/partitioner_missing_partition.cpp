// A Partitioner without partition() must fail to compile with a message naming the member.
// expect: Partitioner: needs `void partition
#include "gestalt/partition/partition.hpp"

struct NotAPartitioner {
  struct Params {};
  Params params;
};

static_assert(gestalt::check_partitioner<NotAPartitioner>());
int main() { return 0; }
