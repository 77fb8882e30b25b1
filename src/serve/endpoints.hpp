#pragma once
// The query endpoints of `theatergen serve` and their parameters: one table that reads requests
// (a GET's query string or a POST's JSON body, into query::QueryParams) and writes the OpenAPI
// document (serve/openapi.cpp). No HTTP here.
#include <string>
#include <vector>

#include "core/options.hpp"
#include "query/answers.hpp"

namespace tg::serve {

enum class ParamType { Point2, Point3, Points3, Box, Number, Bool, Format, Surface, Text };  // Surface: "top" or "terrain"

struct Param {
  std::string name;
  ParamType type;
  bool required;
  std::string description;
  Json byDefault;  // null: none
};

struct Endpoint {
  std::string path;  // "/height"
  std::string kind;  // query kind: height, los, los_batch, viewshed, distance, features
  bool get;          // also answers GET with query parameters (every endpoint answers POST)
  std::string summary;
  std::vector<Param> params;
};

const std::vector<Endpoint>& endpoints();

// A GET's query parameters as the JSON object a POST would send: points "X,Y[,Z]" as arrays of
// numbers ("nan" reads as NaN and is refused later as not finite), numbers, booleans
// (true/false/1/0). Throws tg::Error for an unknown parameter (with a did-you-mean), a repeated
// one or a value that does not read.
Json fromQueryString(const Endpoint& e, const std::vector<std::pair<std::string, std::string>>& params);

// The parameters of a JSON object for `e`: unknown keys (did-you-mean), wrong types and missing
// required ones are tg::Error. `from` and `to` of a batch go to the two lists.
query::QueryParams readParams(const Endpoint& e, const Json& object, std::vector<std::vector<double>>* batchFrom = nullptr,
                              std::vector<std::vector<double>>* batchTo = nullptr);

}  // namespace tg::serve
