#include <filesystem>
#include <fstream>

#include "gestalt/io/png.hpp"
#include "test_util.hpp"

using namespace gestalt;

TEST_CASE("png: writer emits a valid PNG stream with correct CRCs", "[io][png]") {
  Image<Rgb8> img(70000 / 3, 2);  // rows longer than one stored deflate block in total
  for (std::size_t i = 0; i < img.size(); ++i) img[i] = Rgb8{std::uint8_t(i), std::uint8_t(i >> 8), 7};
  const auto path = (std::filesystem::temp_directory_path() / "gestalt_test.png").string();
  write_png_rgb(path, img);
  std::ifstream f(path, std::ios::binary);
  std::vector<std::uint8_t> b((std::istreambuf_iterator<char>(f)), {});
  REQUIRE(b.size() > 8 + 25);
  CHECK(b[1] == 'P');
  // Walk the chunks and check each CRC.
  std::size_t pos = 8;
  int chunks = 0;
  while (pos + 12 <= b.size()) {
    const std::uint32_t len = std::uint32_t(b[pos]) << 24 | std::uint32_t(b[pos + 1]) << 16 | std::uint32_t(b[pos + 2]) << 8 | b[pos + 3];
    REQUIRE(pos + 12 + len <= b.size());
    const std::uint32_t crc = gestalt::detail::crc32(b.data() + pos + 4, len + 4);
    const std::size_t c = pos + 8 + len;
    CHECK(crc == (std::uint32_t(b[c]) << 24 | std::uint32_t(b[c + 1]) << 16 | std::uint32_t(b[c + 2]) << 8 | b[c + 3]));
    pos = c + 4;
    ++chunks;
  }
  CHECK(chunks == 3);
  CHECK(pos == b.size());
  CHECK(gestalt::detail::crc32(reinterpret_cast<const std::uint8_t*>("123456789"), 9) == 0xCBF43926u);
  std::filesystem::remove(path);
  CHECK_THROWS_AS(write_png_rgb(path, Image<Rgb8>()), InvalidArgument);
}
