#pragma once
// Conditions and criteria of the language (paper section 5, "conditional branching structures
// ... based on formula or metadata"; docs/language.md "Conditions and choices").
//
// A small, safe expression grammar: nothing is executed, an expression is parsed into a tree of
// the nodes below and evaluated against variables and quality measures.
//
//   expr    := or
//   or      := and ( "or" and )*
//   and     := not ( "and" not )*
//   not     := "not" not | cmp
//   cmp     := sum ( ("<" | "<=" | ">" | ">=" | "==" | "!=") sum )?
//   sum     := product ( ("+" | "-") product )*
//   product := unary ( ("*" | "/") unary )*
//   unary   := "-" unary | primary
//   primary := NUMBER | STRING | "true" | "false" | "(" expr ")"
//            | "quality" "(" ID ")" "." MEASURE          quality measure of data ID
//            | "var" "(" STRING ")"                       a variable whose name is not an ID
//            | MEASURE                                    in a criterion: the candidate's measure
//            | ID                                         a variable (--var, Variables)
//   MEASURE := ID ( ":" ID )?                             e.g. nodata_share, rmse_vs:Trusted
//   ID      := [A-Za-z_][A-Za-z0-9_.]*   (a data id in quality(...) may also hold '-')
//   STRING  := '...' or "..." (no escapes)
//
// Types: number, string, boolean. Comparisons take two numbers or two strings (== and != also
// two booleans); and/or/not take booleans; + - * / take numbers. A variable is a number when its
// value reads as one, else a string. A measure that is not available (e.g. crs_accuracy of a
// ballpark operation) is NaN: every comparison with it is false.
#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/data_kind.hpp"
#include "core/diagnostics.hpp"

namespace tg {

struct ExprNode {
  enum class Kind { Number, String, Bool, Variable, Measure, Unary, Binary };
  Kind kind = Kind::Number;
  double number = 0;
  std::string text;     // String value, variable name, or operator ("not", "-", "<", "and"...)
  std::string data;     // Measure: the data id ("" = the candidate of a criterion)
  std::string measure;  // Measure: "nodata_share", "rmse_vs:Trusted"
  std::size_t pos = 0;  // 0-based offset in the source text
  std::vector<std::shared_ptr<const ExprNode>> args;
};
using Expr = std::shared_ptr<const ExprNode>;

// Parses `text`; on a syntax error returns null and sets *error (what was expected) and *pos.
Expr parseExpr(const std::string& text, std::string* error, std::size_t* pos);

enum class ExprType { Number, String, Bool };
const char* toString(ExprType t);

struct ExprValue {
  ExprType type = ExprType::Number;
  double number = 0;
  std::string text;
  bool flag = false;
};

// What evaluation looks things up in. `quality(data, measure)` returns NaN when not available;
// it may throw tg::Error.
struct ExprEnv {
  std::function<std::optional<std::string>(const std::string& name)> variable;
  std::function<double(const std::string& data, const std::string& measure)> quality;
  std::string candidate;  // criterion: the data an unqualified MEASURE is about
};
// Throws tg::Error on a type error (check catches those first).
ExprValue evaluateExpr(const Expr& e, const ExprEnv& env);

// Every data id an expression measures (quality(X) and, with `candidate`, unqualified measures;
// also the trusted ids of rmse_vs:T and the like), in order, each once.
std::vector<std::string> exprDataRefs(const Expr& e, const std::string& candidate = {});

// The quality measures of a data kind (docs/language.md "Quality measures"). A measure with a
// parameter is written "name:param" (param: a trusted data id or an attribute name).
struct MeasureDef {
  std::string name;
  DataKind kind;
  bool parameter = false;      // takes ":<id>" / ":<attribute>"
  bool parameterIsData = false;  // the parameter is a trusted data id
  std::string description;
};
const std::vector<MeasureDef>& measureDefs();
// The definition of `measure` ("rmse_vs:T" -> rmse_vs) for `kind`, null when unknown.
const MeasureDef* findMeasure(const std::string& measure, DataKind kind);

// What check needs to know about the names an expression uses.
struct ExprScope {
  const std::map<std::string, std::string>* variables = nullptr;
  // Kind of data `id` when declared before the expression's block; nullopt when not declared
  // at all; `laterPointer` is set when it is declared later (at that pointer).
  std::function<std::optional<DataKind>(const std::string& id, std::string* laterPointer)> data;
  std::function<bool(const std::string& id)> trusted;  // whether `id` is marked "trusted": true
  std::optional<DataKind> candidateKind;                 // criterion: the candidates' kind
};
// Checks names and types; errors go to `diags` at `pointer` with `id`. Returns the type of the
// whole expression when it is sound.
std::optional<ExprType> checkExpr(const Expr& e, const std::string& text, const ExprScope& scope, const std::string& pointer,
                                  const std::string& id, Diagnostics& diags);

}  // namespace tg
