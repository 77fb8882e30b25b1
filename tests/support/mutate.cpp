#include "support/mutate.hpp"

#include <algorithm>
#include <random>

namespace tg::test {

namespace {

std::string mutateOnce(std::string s, std::mt19937_64& rng, const std::vector<std::string>& tokens) {
  const auto pick = [&rng](std::size_t n) { return n == 0 ? std::size_t{0} : static_cast<std::size_t>(rng() % n); };
  switch (rng() % 8) {
    case 0:  // bit flip
      if (!s.empty()) s[pick(s.size())] ^= static_cast<char>(1u << (rng() % 8));
      break;
    case 1:  // byte overwrite (interesting values)
      if (!s.empty()) {
        static const unsigned char v[] = {0x00, 0xff, 0x7f, 0x80, 0x01, 0x20, 0x22, 0x5c};
        s[pick(s.size())] = static_cast<char>(v[rng() % sizeof v]);
      }
      break;
    case 2:  // truncation
      s.resize(pick(s.size() + 1));
      break;
    case 3: {  // remove a span
      const std::size_t a = pick(s.size() + 1), n = std::min(s.size() - a, pick(64) + 1);
      s.erase(a, n);
      break;
    }
    case 4: {  // duplicate a span
      const std::size_t a = pick(s.size() + 1), n = std::min(s.size() - a, pick(256) + 1);
      s.insert(pick(s.size() + 1), s.substr(a, n));
      break;
    }
    case 5: {  // swap two spans of equal length
      const std::size_t n = pick(32) + 1;
      if (s.size() > 2 * n) {
        const std::size_t a = pick(s.size() - n), b = pick(s.size() - n);
        std::string x = s.substr(a, n), y = s.substr(b, n);
        s.replace(a, n, y);
        s.replace(b, n, x);
      }
      break;
    }
    case 6:  // insert a token
      if (!tokens.empty()) s.insert(pick(s.size() + 1), tokens[pick(tokens.size())]);
      break;
    default:  // overwrite with a token
      if (!tokens.empty() && !s.empty()) {
        const std::string& t = tokens[pick(tokens.size())];
        const std::size_t a = pick(s.size());
        s.replace(a, std::min(t.size(), s.size() - a), t);
      }
      break;
  }
  return s;
}

}  // namespace

std::vector<std::string> mutants(const std::vector<std::string>& seeds, std::size_t count, std::uint64_t seed,
                                 const std::vector<std::string>& tokens, std::size_t maxSize) {
  std::vector<std::string> out;
  if (seeds.empty()) return out;
  std::mt19937_64 rng(seed);
  for (const auto& s : seeds) out.push_back(s.substr(0, maxSize));
  while (out.size() < count) {
    std::string m = seeds[static_cast<std::size_t>(rng() % seeds.size())];
    const int steps = 1 + static_cast<int>(rng() % 4);  // stacked mutations, as libFuzzer does
    for (int i = 0; i < steps; ++i) m = mutateOnce(std::move(m), rng, tokens);
    if (m.size() > maxSize) m.resize(maxSize);
    out.push_back(std::move(m));
  }
  return out;
}

}  // namespace tg::test
