// A Classifier without probability() must fail to compile with a message naming the member.
// expect: Classifier: needs `double probability\(const double\*, std::size_t\) const`
#include "gestalt/learn/classifier.hpp"

struct NotAClassifier {
  void train(const gestalt::FeatureMatrix&, const std::vector<int>&) {}
  std::size_t dim() const { return 0; }
};

static_assert(gestalt::check_classifier<NotAClassifier>());
int main() { return 0; }
