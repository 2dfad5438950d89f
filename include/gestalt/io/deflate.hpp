#pragma once
/// \file deflate.hpp
/// A small zlib-format (RFC 1950/1951) compressor for the PNG writer: greedy LZ77 over a 32 KiB
/// window with hash chains, and one dynamic-Huffman block per 64 Ki symbols; no library needed,
/// and simpler than zlib (no lazy matching, one compression level). Decompression is not needed by
/// the core (PNGs are read through the OpenCV adapter).
#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <queue>
#include <vector>

namespace gestalt {
namespace detail {

/// Writes bits least-significant first, as deflate packs them.
class DeflateBits {
public:
  explicit DeflateBits(std::vector<std::uint8_t>& out) : out_(out) {}
  void put(std::uint32_t bits, int count) {
    acc_ |= std::uint64_t(bits) << n_;
    n_ += count;
    while (n_ >= 8) {
      out_.push_back(std::uint8_t(acc_));
      acc_ >>= 8;
      n_ -= 8;
    }
  }
  void flush() {
    if (n_ > 0) out_.push_back(std::uint8_t(acc_));
    acc_ = 0;
    n_ = 0;
  }

private:
  std::vector<std::uint8_t>& out_;
  std::uint64_t acc_ = 0;
  int n_ = 0;
};

/// Huffman code lengths for the given symbol frequencies, none longer than max_bits. Unused
/// symbols get 0; at least two symbols get a code, so that every code is complete.
inline std::vector<std::uint8_t> huffman_lengths(std::vector<std::uint32_t> freq, int max_bits) {
  const std::size_t n = freq.size();
  std::size_t used = 0;
  for (auto f : freq) used += f > 0;
  for (std::size_t s = 0; used < 2 && s < n; ++s)
    if (freq[s] == 0) freq[s] = 1, ++used;
  std::vector<std::uint8_t> len(n, 0);
  for (;;) {
    // Nodes 0..n-1 are leaves; internal nodes follow. parent[] gives each node's depth.
    std::vector<std::uint64_t> weight(freq.begin(), freq.end());
    std::vector<int> parent(n, -1);
    using Item = std::pair<std::uint64_t, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
    for (std::size_t s = 0; s < n; ++s)
      if (freq[s]) heap.push({freq[s], int(s)});
    while (heap.size() > 1) {
      const Item a = heap.top();
      heap.pop();
      const Item b = heap.top();
      heap.pop();
      const int id = int(weight.size());
      weight.push_back(a.first + b.first);
      parent.push_back(-1);
      parent[std::size_t(a.second)] = id;
      parent[std::size_t(b.second)] = id;
      heap.push({a.first + b.first, id});
    }
    std::vector<int> depth(parent.size(), 0);
    for (std::size_t k = parent.size(); k-- > 0;)
      if (parent[k] >= 0) depth[k] = depth[std::size_t(parent[k])] + 1;
    int longest = 0;
    for (std::size_t s = 0; s < n; ++s) {
      len[s] = freq[s] ? std::uint8_t(depth[s]) : 0;
      longest = std::max(longest, int(len[s]));
    }
    if (longest <= max_bits) return len;
    for (auto& f : freq)
      if (f) f = (f + 1) / 2;  // flatten the distribution until the tree is shallow enough
  }
}

/// Canonical codes for the lengths, bit-reversed for least-significant-first output.
inline std::vector<std::uint16_t> huffman_codes(const std::vector<std::uint8_t>& len) {
  std::array<std::uint16_t, 16> count{}, next{};
  for (auto l : len) ++count[l];
  count[0] = 0;
  std::uint16_t code = 0;
  for (int b = 1; b < 16; ++b) {
    code = std::uint16_t((code + count[std::size_t(b - 1)]) << 1);
    next[std::size_t(b)] = code;
  }
  std::vector<std::uint16_t> out(len.size(), 0);
  for (std::size_t s = 0; s < len.size(); ++s) {
    if (!len[s]) continue;
    std::uint16_t c = next[len[s]]++, r = 0;
    for (int b = 0; b < len[s]; ++b) r = std::uint16_t((r << 1) | ((c >> b) & 1));
    out[s] = r;
  }
  return out;
}

struct DeflateTables {
  static constexpr std::array<std::uint16_t, 29> len_base{3,  4,  5,  6,  7,  8,  9,  10, 11,  13,  15,  17,  19,  23, 27,
                                                          31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
  static constexpr std::array<std::uint8_t, 29> len_extra{0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
  static constexpr std::array<std::uint16_t, 30> dist_base{1,   2,   3,   4,   5,   7,    9,    13,   17,   25,   33,   49,   65,    97,    129,
                                                           193, 257, 385, 513, 769, 1025, 1537, 2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577};
  static constexpr std::array<std::uint8_t, 30> dist_extra{0, 0, 0, 0, 1, 1, 2, 2,  3,  3,  4,  4,  5,  5,  6,
                                                           6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13, 13};
  static int length_code(int length) {
    int c = 28;
    while (len_base[std::size_t(c)] > length) --c;
    return c;
  }
  static int dist_code(int dist) {
    int c = 29;
    while (dist_base[std::size_t(c)] > dist) --c;
    return c;
  }
};

/// One LZ77 symbol: a literal byte (dist 0) or a match of `length` bytes `dist` back.
struct Lz77Symbol {
  std::uint16_t length;  ///< literal value when dist == 0
  std::uint16_t dist;
};

/// Emits one final-or-not dynamic-Huffman block of the given symbols.
inline void deflate_block(DeflateBits& bits, const std::vector<Lz77Symbol>& syms, bool last) {
  using T = DeflateTables;
  std::vector<std::uint32_t> lf(286, 0), df(30, 0);
  for (const auto& s : syms) {
    if (s.dist == 0) {
      ++lf[s.length];
    } else {
      ++lf[std::size_t(257 + T::length_code(s.length))];
      ++df[std::size_t(T::dist_code(s.dist))];
    }
  }
  lf[256] = 1;
  const auto ll = huffman_lengths(lf, 15), dl = huffman_lengths(df, 15);
  const auto lc = huffman_codes(ll), dc = huffman_codes(dl);
  std::size_t hlit = 286, hdist = 30;
  while (hlit > 257 && ll[hlit - 1] == 0) --hlit;
  while (hdist > 1 && dl[hdist - 1] == 0) --hdist;
  std::vector<std::uint8_t> lens(ll.begin(), ll.begin() + std::ptrdiff_t(hlit));
  lens.insert(lens.end(), dl.begin(), dl.begin() + std::ptrdiff_t(hdist));
  // Run-length code of the lengths: 16 repeats the previous 3–6 times, 17/18 are 3–10/11–138 zeros.
  struct Cl {
    std::uint8_t sym, extra;
  };
  std::vector<Cl> cl;
  for (std::size_t i = 0; i < lens.size();) {
    std::size_t run = 1;
    while (i + run < lens.size() && lens[i + run] == lens[i]) ++run;
    if (lens[i] == 0 && run >= 3) {
      const std::size_t r = std::min<std::size_t>(run, 138);
      cl.push_back(r >= 11 ? Cl{18, std::uint8_t(r - 11)} : Cl{17, std::uint8_t(r - 3)});
      i += r;
    } else if (lens[i] != 0 && run >= 4) {
      cl.push_back({lens[i], 0});
      const std::size_t r = std::min<std::size_t>(run - 1, 6);
      cl.push_back({16, std::uint8_t(r - 3)});
      i += 1 + r;
    } else {
      cl.push_back({lens[i], 0});
      i += 1;
    }
  }
  std::vector<std::uint32_t> cf(19, 0);
  for (const auto& c : cl) ++cf[c.sym];
  const auto cll = huffman_lengths(cf, 7);
  const auto clc = huffman_codes(cll);
  static constexpr std::array<std::uint8_t, 19> order{16, 17, 18, 0, 8, 7, 9, 6, 10, 5, 11, 4, 12, 3, 13, 2, 14, 1, 15};
  std::size_t hclen = 19;
  while (hclen > 4 && cll[order[hclen - 1]] == 0) --hclen;
  bits.put(last ? 1 : 0, 1);
  bits.put(2, 2);  // dynamic Huffman
  bits.put(std::uint32_t(hlit - 257), 5);
  bits.put(std::uint32_t(hdist - 1), 5);
  bits.put(std::uint32_t(hclen - 4), 4);
  for (std::size_t k = 0; k < hclen; ++k) bits.put(cll[order[k]], 3);
  static constexpr std::array<std::uint8_t, 3> cl_extra_bits{2, 3, 7};
  for (const auto& c : cl) {
    bits.put(clc[c.sym], cll[c.sym]);
    if (c.sym >= 16) bits.put(c.extra, cl_extra_bits[std::size_t(c.sym - 16)]);
  }
  for (const auto& s : syms) {
    if (s.dist == 0) {
      bits.put(lc[s.length], ll[s.length]);
      continue;
    }
    const int l = T::length_code(s.length), d = T::dist_code(s.dist);
    bits.put(lc[std::size_t(257 + l)], ll[std::size_t(257 + l)]);
    bits.put(std::uint32_t(s.length - T::len_base[std::size_t(l)]), T::len_extra[std::size_t(l)]);
    bits.put(dc[std::size_t(d)], dl[std::size_t(d)]);
    bits.put(std::uint32_t(s.dist - T::dist_base[std::size_t(d)]), T::dist_extra[std::size_t(d)]);
  }
  bits.put(lc[256], ll[256]);
}

inline std::uint32_t adler32(const std::uint8_t* p, std::size_t n) {
  std::uint32_t a = 1, b = 0;
  while (n > 0) {
    const std::size_t k = std::min<std::size_t>(n, 5552);  // the largest run without 32-bit overflow
    for (std::size_t i = 0; i < k; ++i) {
      a += p[i];
      b += a;
    }
    a %= 65521;
    b %= 65521;
    p += k;
    n -= k;
  }
  return (b << 16) | a;
}

/// Compresses n bytes into a zlib stream (header, deflate blocks, Adler-32).
inline std::vector<std::uint8_t> zlib_compress(const std::uint8_t* data, std::size_t n) {
  constexpr std::size_t kWindow = 32768, kHashBits = 15, kMaxChain = 48, kNice = 128;
  std::vector<std::uint8_t> out = {0x78, 0x9c};
  DeflateBits bits(out);
  std::vector<std::int64_t> head(std::size_t(1) << kHashBits, -1), prev(kWindow, -1);
  auto hash = [&](std::size_t i) {
    const std::uint32_t v = std::uint32_t(data[i]) | std::uint32_t(data[i + 1]) << 8 | std::uint32_t(data[i + 2]) << 16;
    return (v * 2654435761u) >> (32 - kHashBits);
  };
  auto insert = [&](std::size_t i) {
    if (i + 2 >= n) return;
    const auto h = hash(i);
    prev[i % kWindow] = head[h];
    head[h] = std::int64_t(i);
  };
  std::vector<Lz77Symbol> syms;
  syms.reserve(1 << 16);
  std::size_t i = 0;
  while (i < n) {
    std::size_t best = 0, best_dist = 0;
    if (i + 2 < n) {
      const std::size_t max_len = std::min<std::size_t>(258, n - i);
      std::int64_t cand = head[hash(i)];
      for (std::size_t chain = 0; cand >= 0 && chain < kMaxChain; ++chain) {
        const std::size_t c = std::size_t(cand);
        if (i - c > kWindow - 262) break;  // keep matches inside the window the decoder holds
        if (best == max_len) break;
        if (data[c + best] == data[i + best]) {
          std::size_t l = 0;
          while (l < max_len && data[c + l] == data[i + l]) ++l;
          if (l > best) {
            best = l;
            best_dist = i - c;
            if (l >= kNice) break;
          }
        }
        cand = prev[c % kWindow];
      }
    }
    if (best >= 3) {
      syms.push_back({std::uint16_t(best), std::uint16_t(best_dist)});
      for (std::size_t k = 0; k < best; ++k) insert(i + k);
      i += best;
    } else {
      syms.push_back({data[i], 0});
      insert(i);
      ++i;
    }
    if (syms.size() == (1u << 16)) {
      deflate_block(bits, syms, i == n);
      syms.clear();
    }
  }
  if (!syms.empty() || n == 0) deflate_block(bits, syms, true);
  bits.flush();
  const std::uint32_t a = adler32(data, n);
  for (int s = 24; s >= 0; s -= 8) out.push_back(std::uint8_t(a >> s));
  return out;
}

}  // namespace detail
}  // namespace gestalt
