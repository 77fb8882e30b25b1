// Conditions and criteria (scene/expr.hpp): the grammar, evaluation, and what check refuses.
#include <gtest/gtest.h>

#include <cmath>

#include "scene/expr.hpp"
#include "scene/parse.hpp"
#include "test_catalog.hpp"

using namespace tg;

namespace {

ExprValue eval(const std::string& text, const std::map<std::string, std::string>& vars = {},
               const std::map<std::string, double>& measures = {}) {
  std::string err;
  std::size_t pos = 0;
  const Expr e = parseExpr(text, &err, &pos);
  EXPECT_TRUE(e) << text << ": " << err;
  ExprEnv env;
  env.variable = [&](const std::string& n) -> std::optional<std::string> {
    auto it = vars.find(n);
    if (it == vars.end()) return std::nullopt;
    return it->second;
  };
  env.quality = [&](const std::string& d, const std::string& m) {
    auto it = measures.find(d + "." + m);
    return it == measures.end() ? std::nan("") : it->second;
  };
  return evaluateExpr(e, env);
}

// Diagnostics of a description whose Build and Outputs blocks are given (one DEM acquisition H).
Diagnostics check(const std::string& build, const std::string& outputs, const VariableMap& vars = {}) {
  const std::string text = R"({
    "Variables": { "detail": "high", "limit": "0.05" },
    "Sources": [ { "id": "S", "path": "dem.tif" } ],
    "Populate": [ { "source": "S", "id": "H", "bbox": [1841000, 5171000, 1842000, 5172000] } ],
    "Build": )" + build + R"(,
    "Outputs": )" + outputs + "}";
  Diagnostics d;
  Scene s = parseScene(text, "t.json", d, vars);
  validateScene(s, tg::test::testCatalog(), d);
  return d;
}

}  // namespace

TEST(Expr, EvaluatesComparisonsLogicAndArithmetic) {
  EXPECT_TRUE(eval("1 < 2 and not (3 <= 2)").flag);
  EXPECT_TRUE(eval("detail == \"high\" or detail == 'low'", {{"detail", "low"}}).flag);
  EXPECT_FALSE(eval("detail != 'low'", {{"detail", "low"}}).flag);
  EXPECT_DOUBLE_EQ(eval("-2 * (3 + 1) / 4").number, -2.0);
  EXPECT_TRUE(eval("limit > 0.01", {{"limit", "0.05"}}).flag);  // a variable reading as a number is one
  EXPECT_TRUE(eval("quality(Dem).nodata_share < 0.05", {}, {{"Dem.nodata_share", 0.01}}).flag);
  EXPECT_DOUBLE_EQ(eval("quality(Dem).rmse_vs:Ref * 2", {}, {{"Dem.rmse_vs:Ref", 1.5}}).number, 3.0);
  // an unknown measure (NaN) makes every comparison false
  EXPECT_FALSE(eval("quality(Dem).crs_accuracy < 1").flag);
  EXPECT_FALSE(eval("quality(Dem).crs_accuracy >= 1").flag);
  EXPECT_TRUE(eval("var('my-var') == 'x'", {{"my-var", "x"}}).flag);
}

TEST(Expr, SyntaxErrorsSayWhereAndWhat) {
  struct Case {
    const char* text;
    std::size_t pos;
    const char* says;
  };
  for (const Case& c : {Case{"1 <", 3, "expected a number"}, Case{"(1 < 2", 6, "')'"}, Case{"a = 1", 2, "'=='"},
                        Case{"quality(X)nodata_share", 10, "'.'"}, Case{"\"open", 0, "closing"}, Case{"1 < 2 2", 6, "an operator"}}) {
    std::string err;
    std::size_t pos = 99;
    EXPECT_FALSE(parseExpr(c.text, &err, &pos)) << c.text;
    EXPECT_EQ(pos, c.pos) << c.text << ": " << err;
    EXPECT_NE(err.find(c.says), std::string::npos) << c.text << ": " << err;
  }
}

TEST(Expr, CheckRefusesUnknownNamesTypesAndLaterData) {
  const std::string out = R"([{ "format": "GLTF", "data": ["T"], "file": "a.glb" }])";
  // unknown measure, with a did-you-mean
  Diagnostics d = check(R"([{ "operation": "HeightMapToMesh", "input": "H", "id": "T", "when": "quality(H).nodata_shar < 0.05" }])", out);
  ASSERT_TRUE(d.hasErrors()) << d.format();
  EXPECT_NE(d.format().find("unknown quality measure 'nodata_shar'"), std::string::npos) << d.format();
  EXPECT_NE(d.format().find("did you mean 'nodata_share'?"), std::string::npos) << d.format();
  EXPECT_NE(d.format().find("/Build/0/when"), std::string::npos) << d.format();
  // unknown variable, with a did-you-mean
  d = check(R"([{ "operation": "HeightMapToMesh", "input": "H", "id": "T", "when": "detial == 'high'" }])", out);
  EXPECT_NE(d.format().find("unknown variable 'detial'"), std::string::npos) << d.format();
  EXPECT_NE(d.format().find("did you mean 'detail'?"), std::string::npos) << d.format();
  // type errors: a string compared with a number, a number where a boolean is needed
  d = check(R"([{ "operation": "HeightMapToMesh", "input": "H", "id": "T", "when": "detail < 3" }])", out);
  EXPECT_NE(d.format().find("cannot compare a string with a number"), std::string::npos) << d.format();
  d = check(R"([{ "operation": "HeightMapToMesh", "input": "H", "id": "T", "when": "quality(H).nodata_share" }])", out);
  EXPECT_NE(d.format().find("is a number, not a boolean"), std::string::npos) << d.format();
  // syntax error with its column
  d = check(R"([{ "operation": "HeightMapToMesh", "input": "H", "id": "T", "when": "detail == " }])", out);
  EXPECT_NE(d.format().find("syntax error at column 11"), std::string::npos) << d.format();
  // data declared later
  d = check(R"([{ "operation": "HeightMapToMesh", "input": "H", "id": "T", "when": "quality(T2).nodata_share < 1" },
                { "operation": "HeightMapToMesh", "input": "H", "id": "T2" }])", out);
  EXPECT_NE(d.format().find("data 'T2' is declared later, at /Build/1"), std::string::npos) << d.format();
  // a measure of the wrong kind of data (a model has none)
  d = check(R"([{ "operation": "HeightMapToMesh", "input": "H", "id": "T" }])",
            R"([{ "format": "GLTF", "data": ["T"], "file": "a.glb", "when": "quality(T).count > 0" }])");
  EXPECT_NE(d.format().find("/Outputs/0/when"), std::string::npos) << d.format();
  // rmse_vs needs a trusted data
  d = check(R"([{ "operation": "HeightMapToMesh", "input": "H", "id": "T", "when": "quality(H).rmse_vs:H < 1" }])", out);
  EXPECT_NE(d.format().find("'H' is not marked trusted"), std::string::npos) << d.format();
  // and a sound condition passes
  d = check(R"([{ "operation": "HeightMapToMesh", "input": "H", "id": "T", "when": "quality(H).nodata_share < limit and detail == 'high'" }])",
            R"j([{ "format": "GLTF", "data": ["T"], "file": "a.glb", "when": "not (quality(H).resolution > 10)" }])j");
  EXPECT_FALSE(d.hasErrors()) << d.format();
}
