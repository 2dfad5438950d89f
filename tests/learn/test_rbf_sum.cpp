// The RBF decision sum in blocks of eight (learn/detail/rbf_sum.hpp): its exponential against the
// C library's, and the sum against a one-term-at-a-time evaluation of the same formula, bit for
// bit, which is what makes every clone (baseline, AVX2, AVX-512) give the same decision values.
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "gestalt/learn/svm.hpp"
#include "learn/datasets.hpp"
#include "test_util.hpp"

using namespace gestalt;

namespace {
std::uint64_t bits(double x) {
  std::uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

// f(x) − ρ term by term in the order the blocks take them: support vector i into partial sum
// i mod 8, ‖sv_i − x‖² over the features in order, then the eight sums joined pairwise.
double one_at_a_time(const SvmModel& m, const double* x) {
  double acc[8] = {};
  for (std::size_t i = 0; i < m.coef.size(); ++i) {
    double d = 0;
    for (std::size_t k = 0; k < m.dim; ++k) {
      const double t = m.sv(Eigen::Index(i), Eigen::Index(k)) - x[k];
      d += t * t;
    }
    acc[i % 8] += m.coef[i] * detail::exp_nonpositive(-m.gamma * d);
  }
  return (((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]))) - m.rho;
}
}  // namespace

TEST_CASE("rbf sum: its exponential is within 2 ulp of std::exp on [-708, 0]", "[learn][svm]") {
  double worst = 0;
  for (double x = -708.0; x <= 0; x += 0.0007131) {
    const double e = detail::exp_nonpositive(x), ref = std::exp(x);
    worst = std::max(worst, std::abs(e - ref) / ref);
  }
  INFO("largest relative error " << worst);
  CHECK(worst <= 2 * 0x1p-52);
  CHECK(detail::exp_nonpositive(0.0) == 1.0);
  CHECK(detail::exp_nonpositive(-0.0) == 1.0);
  CHECK(detail::exp_nonpositive(-1e-300) == 1.0);
  CHECK(std::abs(detail::exp_nonpositive(-1.0) - std::exp(-1.0)) <= 0x1p-53);
  // Below −708 the kernel term is zero (e^x < 3.3e−308), never garbage from the exponent bits.
  CHECK(detail::exp_nonpositive(-708.5) == 0.0);
  CHECK(detail::exp_nonpositive(-1e6) == 0.0);
  CHECK(detail::exp_nonpositive(-1e300) == 0.0);
}

TEST_CASE("rbf sum: the blocks give the one-at-a-time sum bit for bit, prepared or not", "[learn][svm]") {
  // Support-vector counts that are and are not multiples of the block, dimensions of the
  // structural (11) and assembly (16) relation sets and odd ones.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (const std::size_t n : {1u, 7u, 8u, 9u, 64u, 203u}) {
    for (const std::size_t dim : {1u, 2u, 11u, 16u}) {
      SvmModel m;
      m.dim = dim;
      m.gamma = 0.7 / double(dim);
      m.rho = 0.3;
      m.sv.resize(Eigen::Index(n), Eigen::Index(dim));
      for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t k = 0; k < dim; ++k) m.sv(Eigen::Index(i), Eigen::Index(k)) = u(rng);
        m.coef.push_back(4 * u(rng));
      }
      SvmModel unprepared = m;
      m.prepare();
      REQUIRE(unprepared.blocks.empty());
      for (int t = 0; t < 20; ++t) {
        std::vector<double> x(dim);
        for (auto& v : x) v = 1.5 * u(rng);
        const double f = m.decision_raw(x.data());
        INFO("n " << n << " dim " << dim);
        CHECK(bits(f) == bits(one_at_a_time(m, x.data())));
        CHECK(bits(f) == bits(unprepared.decision_raw(x.data())));
        // And the C library's exponential summed in the plain order agrees to rounding.
        double plain = 0;
        for (std::size_t i = 0; i < n; ++i)
          plain +=
              m.coef[i] *
              std::exp(-m.gamma * (m.sv.row(Eigen::Index(i)).transpose() - Eigen::Map<Eigen::VectorXd>(x.data(), Eigen::Index(dim))).squaredNorm());
        CHECK(std::abs(f - (plain - m.rho)) <= 1e-12 * (1 + std::abs(plain)));
      }
    }
  }
}

TEST_CASE("rbf sum: a trained model's decisions are the prepared blocks'", "[learn][svm]") {
  // Training and reading a model both prepare it; a model edited by hand and prepared again
  // follows the edit.
  const auto d = test::rings(300, 3);
  SvmParams p;
  p.probability = false;
  SvmModel m = train_svm(d.X, d.y, p);
  REQUIRE(!m.blocks.empty());
  const double before = m.decision_raw(d.X.row(0).data());
  CHECK(bits(before) == bits(one_at_a_time(m, d.X.row(0).data())));
  m.coef[0] *= 2;
  m.prepare();
  CHECK(bits(m.decision_raw(d.X.row(0).data())) == bits(one_at_a_time(m, d.X.row(0).data())));
  CHECK(m.decision_raw(d.X.row(0).data()) != before);
}
