#pragma once
// The estimated in-memory size of one value, before it is read or computed (graph/memory.hpp
// adds these up against --max-memory; io/sources.hpp estimates acquisitions from headers).
#include <cstdint>
#include <string>

#include "core/data_kind.hpp"

namespace tg {

struct SizeEstimate {
  std::uint64_t bytes = 0;
  DataKind kind = DataKind::Any;
  bool known = false;  // false: the size is not known before reading (bytes is 0)
  std::string basis;   // how it was counted, for messages: "4000 x 4000 cells of 4 bytes"
};

}  // namespace tg
