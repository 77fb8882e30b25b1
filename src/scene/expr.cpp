#include "scene/expr.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>

#include "core/strings.hpp"

namespace tg {

namespace {

struct SyntaxError {
  std::string what;
  std::size_t pos;
};

bool idStart(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool idChar(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.'; }

class Parser {
 public:
  explicit Parser(const std::string& t) : t_(t) {}

  Expr parse() {
    Expr e = orExpr();
    skip();
    if (i_ < t_.size()) fail("an operator (and, or, <, ==, +...) or the end of the expression");
    return e;
  }

 private:
  [[noreturn]] void fail(const std::string& expected) const {
    std::string got = i_ < t_.size() ? "'" + t_.substr(i_, 12) + "'" : "the end";
    throw SyntaxError{"expected " + expected + ", got " + got, i_};
  }
  void skip() {
    while (i_ < t_.size() && std::isspace(static_cast<unsigned char>(t_[i_]))) ++i_;
  }
  // The keyword `w` (not followed by an identifier character).
  bool word(const char* w) {
    skip();
    const std::string s(w);
    if (t_.compare(i_, s.size(), s) != 0) return false;
    if (i_ + s.size() < t_.size() && idChar(t_[i_ + s.size()])) return false;
    i_ += s.size();
    return true;
  }
  bool sym(const char* s) {
    skip();
    const std::string x(s);
    if (t_.compare(i_, x.size(), x) != 0) return false;
    i_ += x.size();
    return true;
  }
  std::string ident(bool allowDash = false) {
    skip();
    if (i_ >= t_.size() || !idStart(t_[i_])) fail("a name");
    const std::size_t b = i_;
    while (i_ < t_.size() && (idChar(t_[i_]) || (allowDash && t_[i_] == '-'))) ++i_;
    return t_.substr(b, i_ - b);
  }
  static Expr make(ExprNode n) { return std::make_shared<const ExprNode>(std::move(n)); }
  static Expr binary(std::string op, Expr a, Expr b, std::size_t pos) {
    ExprNode n;
    n.kind = ExprNode::Kind::Binary;
    n.text = std::move(op);
    n.pos = pos;
    n.args = {std::move(a), std::move(b)};
    return make(std::move(n));
  }

  Expr orExpr() {
    Expr e = andExpr();
    for (;;) {
      skip();
      const std::size_t p = i_;
      if (!word("or")) return e;
      e = binary("or", e, andExpr(), p);
    }
  }
  Expr andExpr() {
    Expr e = notExpr();
    for (;;) {
      skip();
      const std::size_t p = i_;
      if (!word("and")) return e;
      e = binary("and", e, notExpr(), p);
    }
  }
  Expr notExpr() {
    skip();
    const std::size_t p = i_;
    if (word("not")) {
      ExprNode n;
      n.kind = ExprNode::Kind::Unary;
      n.text = "not";
      n.pos = p;
      n.args = {notExpr()};
      return make(std::move(n));
    }
    return cmp();
  }
  Expr cmp() {
    Expr e = sum();
    skip();
    const std::size_t p = i_;
    for (const char* op : {"<=", ">=", "==", "!=", "<", ">"})
      if (sym(op)) return binary(op, e, sum(), p);
    if (sym("=")) {
      i_ = p;
      fail("'==' (a comparison; '=' alone is not an operator)");
    }
    return e;
  }
  Expr sum() {
    Expr e = product();
    for (;;) {
      skip();
      const std::size_t p = i_;
      if (sym("+")) e = binary("+", e, product(), p);
      else if (sym("-")) e = binary("-", e, product(), p);
      else return e;
    }
  }
  Expr product() {
    Expr e = unary();
    for (;;) {
      skip();
      const std::size_t p = i_;
      if (sym("*")) e = binary("*", e, unary(), p);
      else if (sym("/")) e = binary("/", e, unary(), p);
      else return e;
    }
  }
  Expr unary() {
    skip();
    const std::size_t p = i_;
    if (sym("-")) {
      ExprNode n;
      n.kind = ExprNode::Kind::Unary;
      n.text = "-";
      n.pos = p;
      n.args = {unary()};
      return make(std::move(n));
    }
    return primary();
  }
  std::string measureName() {
    std::string m = ident();
    skip();
    if (i_ < t_.size() && t_[i_] == ':') {
      ++i_;
      m += ":" + ident(true);
    }
    return m;
  }
  std::string quoted() {
    const char q = t_[i_];
    const std::size_t b = ++i_;
    while (i_ < t_.size() && t_[i_] != q) ++i_;
    if (i_ >= t_.size()) {
      i_ = b - 1;
      fail(std::string("a closing ") + q + " for the string starting here");
    }
    return t_.substr(b, i_++ - b);
  }
  Expr primary() {
    skip();
    ExprNode n;
    n.pos = i_;
    if (i_ >= t_.size()) fail("a number, a string, a name or '('");
    const char c = t_[i_];
    if (c == '(') {
      ++i_;
      Expr e = orExpr();
      if (!sym(")")) fail("')'");
      return e;
    }
    if (std::isdigit(static_cast<unsigned char>(c)) || c == '.') {
      const char* b = t_.c_str() + i_;
      char* end = nullptr;
      n.number = std::strtod(b, &end);
      if (end == b) fail("a number");
      i_ += static_cast<std::size_t>(end - b);
      n.kind = ExprNode::Kind::Number;
      return make(std::move(n));
    }
    if (c == '"' || c == '\'') {
      n.kind = ExprNode::Kind::String;
      n.text = quoted();
      return make(std::move(n));
    }
    if (!idStart(c)) fail("a number, a string, a name or '('");
    if (word("true") || word("false")) {
      n.kind = ExprNode::Kind::Bool;
      n.number = t_[n.pos] == 't' ? 1 : 0;
      return make(std::move(n));
    }
    const std::size_t save = i_;
    if (word("quality")) {
      if (sym("(")) {
        n.kind = ExprNode::Kind::Measure;
        n.data = ident(true);
        if (!sym(")")) fail("')' after the data id");
        if (!sym(".")) fail("'.' and a measure name after quality(...), e.g. quality(Dem).nodata_share");
        n.measure = measureName();
        return make(std::move(n));
      }
      i_ = save;
    }
    if (word("var")) {
      if (sym("(")) {
        skip();
        if (i_ >= t_.size() || (t_[i_] != '"' && t_[i_] != '\'')) fail("a quoted variable name");
        n.kind = ExprNode::Kind::Variable;
        n.text = quoted();
        if (!sym(")")) fail("')'");
        return make(std::move(n));
      }
      i_ = save;
    }
    // A measure of the candidate (criteria) or a variable: told apart by check and evaluation.
    n.kind = ExprNode::Kind::Variable;
    n.text = measureName();
    return make(std::move(n));
  }

  const std::string& t_;
  std::size_t i_ = 0;
};

bool isNumber(const std::string& s, double* v) {
  if (s.empty()) return false;
  char* end = nullptr;
  const double x = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size()) return false;
  if (v) *v = x;
  return true;
}

}  // namespace

Expr parseExpr(const std::string& text, std::string* error, std::size_t* pos) {
  try {
    return Parser(text).parse();
  } catch (const SyntaxError& e) {
    if (error) *error = e.what;
    if (pos) *pos = e.pos;
    return nullptr;
  }
}

const char* toString(ExprType t) {
  switch (t) {
    case ExprType::Number: return "number";
    case ExprType::String: return "string";
    case ExprType::Bool: return "boolean";
  }
  return "?";
}

const std::vector<MeasureDef>& measureDefs() {
  using K = DataKind;
  static const std::vector<MeasureDef> v = {
      {"resolution", K::Elevation, false, false, "cell size, metres (the larger of the two axes; CRS units when not metric)"},
      {"coverage", K::Elevation, false, false, "share (0..1) of the requested bbox covered by valid cells (1 without a bbox: of the grid)"},
      {"nodata_share", K::Elevation, false, false, "share (0..1) of the grid's cells that are NoData"},
      {"min", K::Elevation, false, false, "lowest valid height, metres"},
      {"max", K::Elevation, false, false, "highest valid height, metres"},
      {"crs_accuracy", K::Elevation, false, false,
       "accuracy of the PROJ operation that reprojected it, metres (0: not reprojected, or a conversion alone such as a projection "
       "change on one datum; NaN / \"unknown\": ballpark or not known)"},
      {"bias_vs", K::Elevation, true, true, "mean of (this - trusted) over their overlap, metres"},
      {"rmse_vs", K::Elevation, true, true, "root mean square of (this - trusted) over their overlap, metres"},
      {"max_diff_vs", K::Elevation, true, true, "largest |this - trusted| over their overlap, metres"},
      {"compared_share_vs", K::Elevation, true, true, "share (0..1) of this raster's cells compared with the trusted one"},
      {"count", K::Features, false, false, "number of features"},
      {"invalid", K::Features, false, false,
       "features whose geometry is not OGC-valid as read (GEOS through OGR: self-intersections, holes outside their shell...) or is "
       "empty, not finite or degenerate (ring of < 3 points, line of < 2)"},
      {"repaired", K::Features, false, false, "geometries the operations made from it repaired (GEOS MakeValid: addBuildingsToMesh, addVegetation)"},
      {"invalid_share", K::Features, false, false, "invalid / count"},
      {"attribute_share", K::Features, true, false, "share (0..1) of features with a non-empty value of the attribute"},
      {"count", K::PointCloud, false, false, "number of points"},
      {"points_per_m2", K::PointCloud, false, false, "points per square metre of the bbox (the cloud's extent without one)"},
      {"coverage", K::PointCloud, false, false, "share (0..1) of the cells of a 64 x 64 grid over the bbox (the extent without one) holding at least one point"},
      {"class_share", K::PointCloud, true, false, "share (0..1) of points of ASPRS class N (class_share:2 = ground)"},
  };
  return v;
}

const MeasureDef* findMeasure(const std::string& measure, DataKind kind) {
  const auto colon = measure.find(':');
  const std::string name = measure.substr(0, colon);
  const bool hasParam = colon != std::string::npos;
  for (const auto& m : measureDefs())
    if (m.name == name && (kind == DataKind::Any || m.kind == kind) && m.parameter == hasParam) return &m;
  return nullptr;
}

namespace {

std::vector<std::string> measureNames(DataKind kind) {
  std::vector<std::string> out;
  for (const auto& m : measureDefs())
    if (kind == DataKind::Any || m.kind == kind) out.push_back(m.parameter ? m.name + ":<" + (m.parameterIsData ? "trusted id" : "name") + ">" : m.name);
  return out;
}

std::vector<std::string> bareMeasureNames(DataKind kind) {
  std::vector<std::string> out;
  for (const auto& m : measureDefs())
    if (kind == DataKind::Any || m.kind == kind) out.push_back(m.name);
  return out;
}

class Checker {
 public:
  Checker(const std::string& text, const ExprScope& s, const std::string& p, const std::string& id, Diagnostics& d)
      : text_(text), s_(s), p_(p), id_(id), d_(d) {}

  std::optional<ExprType> type(const Expr& e) {
    using Kd = ExprNode::Kind;
    switch (e->kind) {
      case Kd::Number: return ExprType::Number;
      case Kd::String: return ExprType::String;
      case Kd::Bool: return ExprType::Bool;
      case Kd::Variable: return variable(*e);
      case Kd::Measure: return measure(*e, e->data);
      case Kd::Unary: {
        const auto a = type(e->args[0]);
        const ExprType want = e->text == "not" ? ExprType::Bool : ExprType::Number;
        if (a && *a != want) return bad(*e, "'" + e->text + "' takes a " + toString(want) + ", got a " + toString(*a));
        return a ? std::optional<ExprType>(want) : std::nullopt;
      }
      case Kd::Binary: return binary(*e);
    }
    return std::nullopt;
  }

 private:
  std::string at(const ExprNode& n) const { return " (at column " + std::to_string(n.pos + 1) + " of \"" + text_ + "\")"; }
  std::nullopt_t bad(const ExprNode& n, const std::string& msg, const std::string& hint = {}) {
    d_.error(p_, id_, "condition: " + msg + at(n), hint);
    return std::nullopt;
  }

  std::optional<ExprType> variable(const ExprNode& n) {
    if (s_.candidateKind && n.text.find(':') != std::string::npos) return measure(n, {});
    if (s_.candidateKind && findMeasure(n.text, *s_.candidateKind)) return measure(n, {});
    if (s_.variables) {
      if (auto it = s_.variables->find(n.text); it != s_.variables->end())
        return isNumber(it->second, nullptr) ? ExprType::Number : ExprType::String;
    }
    std::vector<std::string> names;
    if (s_.variables)
      for (const auto& [k, v] : *s_.variables) names.push_back(k);
    if (s_.candidateKind) {
      auto m = bareMeasureNames(*s_.candidateKind);
      names.insert(names.end(), m.begin(), m.end());
    }
    const std::string close = closestMatch(n.text, names);
    return bad(n, std::string("unknown ") + (s_.candidateKind ? "measure or variable" : "variable") + " '" + n.text + "'",
               close.empty() ? (s_.candidateKind ? "give a quality measure of the candidates (" + join(measureNames(*s_.candidateKind), ", ") +
                                                       ") or a variable defined in \"Variables\" or with --var"
                                                 : "define it in \"Variables\" or pass --var " + n.text + "=VALUE; quality measures are written quality(ID).measure")
                             : "did you mean '" + close + "'?");
  }

  std::optional<ExprType> measure(const ExprNode& n, const std::string& data) {
    DataKind kind = DataKind::Any;
    const std::string name = n.kind == ExprNode::Kind::Measure ? n.measure : n.text;
    if (!data.empty()) {
      std::string later;
      const auto k = s_.data ? s_.data(data, &later) : std::optional<DataKind>(DataKind::Any);
      if (!k) {
        if (!later.empty())
          return bad(n, "data '" + data + "' is declared later, at " + later,
                     "move " + later + " before this block: a condition can only measure data declared before it");
        return bad(n, "quality(" + data + "): no data '" + data + "'", "name a data id of Populate or Build");
      }
      kind = *k;
    } else {
      kind = s_.candidateKind.value_or(DataKind::Any);
    }
    const MeasureDef* m = findMeasure(name, kind);
    if (!m) {
      const std::string bare = name.substr(0, name.find(':'));
      const auto names = bareMeasureNames(kind);
      const std::string close = closestMatch(bare, names);
      std::string hint = close.empty() || close == bare ? "the measures of " + std::string(toString(kind)) + " are: " + join(measureNames(kind), ", ")
                                                        : "did you mean '" + close + "'?";
      if (kind == DataKind::Image || kind == DataKind::Model) hint = "only elevation rasters, feature sets and point clouds have quality measures";
      return bad(n, "unknown quality measure '" + name + "' of " + toString(kind) + (data.empty() ? "" : " '" + data + "'"), hint);
    }
    if (m->parameterIsData) {
      const std::string t = name.substr(name.find(':') + 1);
      std::string later;
      const auto k = s_.data ? s_.data(t, &later) : std::optional<DataKind>(DataKind::Elevation);
      if (!k)
        return bad(n, later.empty() ? "no data '" + t + "' to compare with" : "trusted data '" + t + "' is declared later, at " + later,
                   later.empty() ? "name an elevation marked \"trusted\": true" : "move " + later + " before this block");
      if (*k != DataKind::Elevation && *k != DataKind::Any) return bad(n, "'" + t + "' is a " + toString(*k) + ", not an elevation raster");
      if (s_.trusted && !s_.trusted(t))
        return bad(n, "'" + t + "' is not marked trusted", "add \"trusted\": true to its Populate block (or its source)");
    }
    return ExprType::Number;
  }

  std::optional<ExprType> binary(const ExprNode& n) {
    const auto a = type(n.args[0]);
    const auto b = type(n.args[1]);
    if (!a || !b) return std::nullopt;
    const std::string& op = n.text;
    if (op == "and" || op == "or") {
      if (*a != ExprType::Bool || *b != ExprType::Bool)
        return bad(n, "'" + op + "' takes two booleans, got a " + toString(*a) + " and a " + toString(*b), "compare values first, e.g. x < 0.05 and y == \"high\"");
      return ExprType::Bool;
    }
    if (op == "+" || op == "-" || op == "*" || op == "/") {
      if (*a != ExprType::Number || *b != ExprType::Number)
        return bad(n, "'" + op + "' takes two numbers, got a " + toString(*a) + " and a " + toString(*b));
      return ExprType::Number;
    }
    const bool eq = op == "==" || op == "!=";
    if (*a != *b || (!eq && *a == ExprType::Bool))
      return bad(n, "'" + op + "' cannot compare a " + std::string(toString(*a)) + " with a " + toString(*b),
                 "compare numbers with numbers and strings with strings (quote string values: \"high\")");
    return ExprType::Bool;
  }

  const std::string& text_;
  const ExprScope& s_;
  const std::string& p_;
  const std::string& id_;
  Diagnostics& d_;
};

void collect(const Expr& e, const std::string& candidate, std::vector<std::string>& out) {
  auto add = [&](const std::string& id) {
    if (!id.empty() && std::find(out.begin(), out.end(), id) == out.end()) out.push_back(id);
  };
  if (e->kind == ExprNode::Kind::Measure || (e->kind == ExprNode::Kind::Variable && !candidate.empty())) {
    const std::string name = e->kind == ExprNode::Kind::Measure ? e->measure : e->text;
    if (e->kind == ExprNode::Kind::Measure) add(e->data);
    else if (findMeasure(name, DataKind::Any)) add(candidate);
    if (const MeasureDef* m = findMeasure(name, DataKind::Any); m && m->parameterIsData) add(name.substr(name.find(':') + 1));
  }
  for (const auto& a : e->args) collect(a, candidate, out);
}

}  // namespace

std::optional<ExprType> checkExpr(const Expr& e, const std::string& text, const ExprScope& scope, const std::string& pointer,
                                  const std::string& id, Diagnostics& diags) {
  const std::size_t before = diags.errorCount();
  Checker c(text, scope, pointer, id, diags);
  auto t = c.type(e);
  if (diags.errorCount() != before) return std::nullopt;
  return t;
}

std::vector<std::string> exprDataRefs(const Expr& e, const std::string& candidate) {
  std::vector<std::string> out;
  if (e) collect(e, candidate, out);
  return out;
}

ExprValue evaluateExpr(const Expr& e, const ExprEnv& env) {
  using Kd = ExprNode::Kind;
  ExprValue v;
  auto num = [](double x) {
    ExprValue r;
    r.number = x;
    return r;
  };
  auto boolean = [](bool b) {
    ExprValue r;
    r.type = ExprType::Bool;
    r.flag = b;
    return r;
  };
  switch (e->kind) {
    case Kd::Number: return num(e->number);
    case Kd::String: v.type = ExprType::String; v.text = e->text; return v;
    case Kd::Bool: return boolean(e->number != 0);
    case Kd::Measure: return num(env.quality(e->data, e->measure));
    case Kd::Variable: {
      if (!env.candidate.empty() && findMeasure(e->text, DataKind::Any)) return num(env.quality(env.candidate, e->text));
      const auto s = env.variable ? env.variable(e->text) : std::nullopt;
      if (!s) throw Error("condition: unknown variable '" + e->text + "'", "define it in \"Variables\" or with --var");
      double x = 0;
      if (isNumber(*s, &x)) return num(x);
      v.type = ExprType::String;
      v.text = *s;
      return v;
    }
    case Kd::Unary: {
      const ExprValue a = evaluateExpr(e->args[0], env);
      if (e->text == "not") return boolean(!a.flag);
      return num(-a.number);
    }
    case Kd::Binary: {
      const std::string& op = e->text;
      const ExprValue a = evaluateExpr(e->args[0], env);
      if (op == "and" && !a.flag) return boolean(false);
      if (op == "or" && a.flag) return boolean(true);
      const ExprValue b = evaluateExpr(e->args[1], env);
      if (op == "and" || op == "or") return boolean(b.flag);
      if (op == "+") return num(a.number + b.number);
      if (op == "-") return num(a.number - b.number);
      if (op == "*") return num(a.number * b.number);
      if (op == "/") return num(a.number / b.number);
      if (a.type != b.type) throw Error("condition: '" + op + "' compares a " + toString(a.type) + " with a " + toString(b.type));
      int c = 0;
      if (a.type == ExprType::Number) {
        if (std::isnan(a.number) || std::isnan(b.number)) return boolean(false);
        c = a.number < b.number ? -1 : a.number > b.number ? 1 : 0;
      } else if (a.type == ExprType::String) {
        c = a.text < b.text ? -1 : a.text > b.text ? 1 : 0;
      } else {
        c = a.flag == b.flag ? 0 : 1;
      }
      if (op == "<") return boolean(c < 0);
      if (op == "<=") return boolean(c <= 0);
      if (op == ">") return boolean(c > 0);
      if (op == ">=") return boolean(c >= 0);
      if (op == "==") return boolean(c == 0);
      return boolean(c != 0);
    }
  }
  return v;
}

}  // namespace tg
