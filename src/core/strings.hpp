#pragma once
// Small string helpers used across theatergen (spelling suggestions, case folding).
#include <string>
#include <string_view>
#include <vector>

namespace tg {

// Levenshtein edit distance, case-insensitive.
std::size_t editDistance(std::string_view a, std::string_view b);

// The candidate closest to `word` if it is close enough to be a plausible typo
// (distance <= max(2, len/3)); empty when nothing is close.
std::string closestMatch(std::string_view word, const std::vector<std::string>& candidates);

// "did you mean 'x'?" or, with no close candidate, "expected one of: a, b, c".
std::string didYouMean(std::string_view word, const std::vector<std::string>& candidates);

std::string toLower(std::string_view s);
bool iequals(std::string_view a, std::string_view b);
std::string join(const std::vector<std::string>& items, std::string_view sep);
// The items of a `sep`-separated list, each trimmed of spaces and tabs; empty items dropped
// ("landuse, natural," -> {"landuse", "natural"}).
std::vector<std::string> splitList(std::string_view s, char sep = ',');

// Escapes a key for use as one RFC 6901 JSON pointer segment ("~" -> "~0", "/" -> "~1").
std::string pointerSegment(std::string_view key);

}  // namespace tg
