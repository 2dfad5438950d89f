#include "gestalt/io/detail/lzf.hpp"
#include "gestalt/synth/scene.hpp"
#include "test_util.hpp"

using gestalt::detail::lzf_compress;
using gestalt::detail::lzf_decompress;

TEST_CASE("lzf: compress then decompress restores the input", "[io][lzf]") {
  gestalt::detail::Rng rng(3);
  for (std::size_t n : {0u, 1u, 2u, 3u, 31u, 32u, 33u, 1000u, 70000u}) {
    for (int kind = 0; kind < 3; ++kind) {
      std::vector<std::uint8_t> in(n);
      for (std::size_t i = 0; i < n; ++i)
        in[i] = kind == 0 ? std::uint8_t(rng.next()) : kind == 1 ? std::uint8_t(i % 7) : std::uint8_t((i / 300) & 0xff);
      const auto c = lzf_compress(in.data(), in.size());
      std::vector<std::uint8_t> out(n);
      INFO("n=" << n << " kind=" << kind);
      REQUIRE(lzf_decompress(c.data(), c.size(), out.data(), n));
      CHECK(out == in);
      if (kind > 0 && n > 100) CHECK(c.size() < n / 4);  // repetitive data really compresses
    }
  }
}

TEST_CASE("lzf: malformed streams are rejected without overrun", "[io][lzf]") {
  std::vector<std::uint8_t> out(16);
  const std::uint8_t literal_too_long[] = {5, 'a', 'b'};
  CHECK_FALSE(lzf_decompress(literal_too_long, 3, out.data(), 16));
  const std::uint8_t ref_before_start[] = {0, 'a', 0x20, 5};
  CHECK_FALSE(lzf_decompress(ref_before_start, 4, out.data(), 16));
  const std::uint8_t missing_offset[] = {0, 'a', 0x20};
  CHECK_FALSE(lzf_decompress(missing_offset, 3, out.data(), 16));
  const std::uint8_t too_short_output[] = {0, 'a'};
  CHECK_FALSE(lzf_decompress(too_short_output, 2, out.data(), 16));
  const std::uint8_t overfill[] = {0, 'a', 0xE0, 200, 0};
  CHECK_FALSE(lzf_decompress(overfill, 5, out.data(), 16));
  const std::uint8_t ok[] = {0, 'a', 0x20, 0};  // 'a' then copy 3 from 1 back
  CHECK(lzf_decompress(ok, 4, out.data(), 4));
  CHECK(std::string(out.begin(), out.begin() + 4) == "aaaa");
}
