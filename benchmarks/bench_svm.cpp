// SVM training (with probability estimates) and probability prediction, ours beside libsvm in
// the same binary on the same data (both single-threaded: run with OMP_NUM_THREADS=1, Debian's
// libsvm is built with OpenMP).
#include <benchmark/benchmark.h>

#include "gestalt/learn/svm.hpp"
#include "learn/datasets.hpp"

#ifdef GESTALT_BENCH_WITH_LIBSVM
#include <libsvm/svm.h>
#endif

using namespace gestalt;

namespace {
// 10 000 samples × 11 features: two noisy rings plus nine noise dimensions.
const test::Data& train_data() {
  static const test::Data d = test::rings(10000, 101, 9);
  return d;
}
const test::Data& query_data() {
  static const test::Data d = test::rings(1000, 102, 9);
  return d;
}
constexpr double kC = 1.0, kGamma = 1.0 / 11.0;

void BM_gestalt_svm_train(benchmark::State& st) {
  SvmParams p;
  p.C = kC;
  p.gamma = kGamma;
  std::size_t nsv = 0;
  for (auto _ : st) {
    const SvmModel m = train_svm(train_data().X, train_data().y, p);
    nsv = m.support_vectors();
    benchmark::DoNotOptimize(m.rho);
  }
  st.counters["sv"] = double(nsv);
}

void BM_gestalt_svm_predict(benchmark::State& st) {
  SvmParams p;
  p.C = kC;
  p.gamma = kGamma;
  static const SvmModel m = train_svm(train_data().X, train_data().y, p);
  const auto& q = query_data();
  for (auto _ : st) {
    double s = 0;
    for (Eigen::Index i = 0; i < q.X.rows(); ++i) s += m.probability(q.X.row(i).data(), std::size_t(q.X.cols()));
    benchmark::DoNotOptimize(s);
  }
  st.counters["sv"] = double(m.support_vectors());
}

#ifdef GESTALT_BENCH_WITH_LIBSVM
struct LibsvmData {
  std::vector<std::vector<svm_node>> nodes;
  std::vector<svm_node*> rows;
  std::vector<double> labels;
  svm_problem prob{};
  svm_parameter param{};
  explicit LibsvmData(const test::Data& d) {
    for (Eigen::Index i = 0; i < d.X.rows(); ++i) {
      std::vector<svm_node> n;
      for (Eigen::Index k = 0; k < d.X.cols(); ++k) n.push_back({int(k) + 1, d.X(i, k)});
      n.push_back({-1, 0});
      nodes.push_back(std::move(n));
      labels.push_back(d.y[std::size_t(i)]);
    }
    for (auto& n : nodes) rows.push_back(n.data());
    prob.l = int(rows.size());
    prob.y = labels.data();
    prob.x = rows.data();
    param.svm_type = C_SVC;
    param.kernel_type = RBF;
    param.gamma = kGamma;
    param.C = kC;
    param.eps = 1e-3;
    param.cache_size = 100;
    param.shrinking = 1;
    param.probability = 1;
  }
};
void quiet(const char*) {}

void BM_libsvm_train(benchmark::State& st) {
  svm_set_print_string_function(quiet);
  LibsvmData d(train_data());
  int nsv = 0;
  for (auto _ : st) {
    svm_model* m = svm_train(&d.prob, &d.param);
    nsv = svm_get_nr_sv(m);
    svm_free_and_destroy_model(&m);
  }
  st.counters["sv"] = double(nsv);
}

void BM_libsvm_predict(benchmark::State& st) {
  svm_set_print_string_function(quiet);
  static LibsvmData d(train_data());
  static svm_model* m = svm_train(&d.prob, &d.param);
  LibsvmData q(query_data());
  double pe[2];
  for (auto _ : st) {
    double s = 0;
    for (auto* x : q.rows) {
      svm_predict_probability(m, x, pe);
      s += pe[0];
    }
    benchmark::DoNotOptimize(s);
  }
  st.counters["sv"] = double(svm_get_nr_sv(m));
}
#endif
}  // namespace

BENCHMARK(BM_gestalt_svm_train)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_gestalt_svm_predict)->Unit(benchmark::kMillisecond);
#ifdef GESTALT_BENCH_WITH_LIBSVM
BENCHMARK(BM_libsvm_train)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_libsvm_predict)->Unit(benchmark::kMillisecond);
#endif
BENCHMARK_MAIN();
