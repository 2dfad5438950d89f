#pragma once
/// \file lzf.hpp
/// LZF compression as used by PCD `binary_compressed` (our own implementation of the published
/// format: a control byte < 32 starts a literal run of ctrl+1 bytes; otherwise the top 3 bits give
/// a match length − 2 (7 = one extra length byte follows) and the low 5 bits plus the next byte an
/// offset − 1 into the output written so far).
#include <cstddef>
#include <cstdint>
#include <algorithm>
#include <cstring>
#include <vector>

namespace gestalt::detail {

/// Decompresses in[0, n) into exactly out_size bytes of out. Returns false (never reads or
/// writes out of bounds) when the stream is malformed, overruns, or does not fill out exactly.
inline bool lzf_decompress(const std::uint8_t* in, std::size_t n, std::uint8_t* out, std::size_t out_size) {
  const std::uint8_t* ip = in;
  const std::uint8_t* const in_end = in + n;
  std::uint8_t* op = out;
  std::uint8_t* const out_end = out + out_size;
  while (ip < in_end) {
    const unsigned ctrl = *ip++;
    if (ctrl < 32) {
      const std::size_t len = ctrl + 1;
      if (std::size_t(in_end - ip) < len || std::size_t(out_end - op) < len) return false;
      std::memcpy(op, ip, len);
      op += len;
      ip += len;
    } else {
      std::size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_end) return false;
        len += *ip++;
      }
      if (ip >= in_end) return false;
      const std::size_t back = (std::size_t(ctrl & 0x1f) << 8) + *ip++ + 1;
      len += 2;
      if (back > std::size_t(op - out) || std::size_t(out_end - op) < len) return false;
      const std::uint8_t* ref = op - back;
      for (std::size_t i = 0; i < len; ++i) op[i] = ref[i];  // may overlap: byte by byte
      op += len;
    }
  }
  return op == out_end;
}

/// Compresses in[0, n) into an LZF stream (greedy, hash of 3-byte prefixes, 8 KiB window).
inline std::vector<std::uint8_t> lzf_compress(const std::uint8_t* in, std::size_t n) {
  std::vector<std::uint8_t> out;
  out.reserve(n + n / 32 + 16);
  constexpr unsigned kHashBits = 14;
  constexpr std::size_t kMaxOff = 8192, kMaxLen = 264;
  std::vector<std::uint32_t> table(std::size_t(1) << kHashBits, 0xffffffffu);
  std::size_t lit_start = 0;  // start of the pending literal run
  auto flush_literals = [&](std::size_t end) {
    while (lit_start < end) {
      const std::size_t run = std::min<std::size_t>(32, end - lit_start);
      out.push_back(std::uint8_t(run - 1));
      out.insert(out.end(), in + lit_start, in + lit_start + run);
      lit_start += run;
    }
  };
  auto hash = [&](std::size_t i) {
    const std::uint32_t v = std::uint32_t(in[i]) << 16 | std::uint32_t(in[i + 1]) << 8 | in[i + 2];
    return (v * 2654435761u) >> (32 - kHashBits);
  };
  std::size_t i = 0;
  while (i + 2 < n) {
    const std::uint32_t h = hash(i);
    const std::uint32_t cand = table[h];
    table[h] = std::uint32_t(i);
    if (cand != 0xffffffffu && i - cand <= kMaxOff && in[cand] == in[i] && in[cand + 1] == in[i + 1] &&
        in[cand + 2] == in[i + 2]) {
      std::size_t len = 3;
      const std::size_t max_len = std::min(kMaxLen, n - i);
      while (len < max_len && in[cand + len] == in[i + len]) ++len;
      flush_literals(i);
      const std::size_t off = i - cand - 1, l = len - 2;
      if (l < 7) {
        out.push_back(std::uint8_t((l << 5) | (off >> 8)));
      } else {
        out.push_back(std::uint8_t((7u << 5) | (off >> 8)));
        out.push_back(std::uint8_t(l - 7));
      }
      out.push_back(std::uint8_t(off & 0xff));
      // Index a few positions inside the match so later data can refer to it.
      const std::size_t end = i + len;
      for (std::size_t j = i + 1; j < end && j + 2 < n; j += (len > 16 ? 4 : 1)) table[hash(j)] = std::uint32_t(j);
      i = end;
      lit_start = i;
    } else {
      ++i;
    }
  }
  flush_literals(n);
  return out;
}

}  // namespace gestalt::detail
