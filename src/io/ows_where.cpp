// The "where" of WFS acquisitions as an OGC Filter: a small recursive-descent parser of SQL-like
// comparisons joined by AND / OR / NOT (io/ows.hpp, whereToFilter).
#include <cctype>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "core/strings.hpp"
#include "io/ows.hpp"
#include "io/ows_common.hpp"

namespace tg::io {

namespace {

class WhereParser {
 public:
  WhereParser(const std::string& text, bool fes2) : s_(text), fes2_(fes2), p_(fes2 ? "fes:" : "ogc:") {}

  std::string parse() {
    std::string out = orExpr();
    skip();
    if (i_ < s_.size()) error("unexpected '" + s_.substr(i_, 20) + "'");
    return out;
  }

 private:
  [[noreturn]] void error(const std::string& what) const {
    throw Error("\"where\": " + what + " at character " + std::to_string(i_ + 1) + " of '" + s_ + "'",
                "write comparisons such as type = 'house', height > 10, name LIKE 'A%', name IS NULL, joined by AND / OR");
  }
  void skip() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  bool keyword(const char* kw) {
    skip();
    const std::size_t n = std::char_traits<char>::length(kw);
    if (s_.size() - i_ < n || !iequals(s_.substr(i_, n), kw)) return false;
    if (i_ + n < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[i_ + n])) || s_[i_ + n] == '_')) return false;
    i_ += n;
    return true;
  }
  bool symbol(const char* sym) {
    skip();
    const std::size_t n = std::char_traits<char>::length(sym);
    if (s_.compare(i_, n, sym) != 0) return false;
    i_ += n;
    return true;
  }
  std::string ident() {
    skip();
    std::string id;
    if (i_ < s_.size() && s_[i_] == '"') {
      const std::size_t e = s_.find('"', i_ + 1);
      if (e == std::string::npos) error("unterminated quoted name");
      id = s_.substr(i_ + 1, e - i_ - 1);
      i_ = e + 1;
    } else {
      while (i_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[i_])) || s_[i_] == '_' || s_[i_] == ':' || s_[i_] == '.')) id += s_[i_++];
    }
    if (id.empty()) error("expected a property name");
    return id;
  }
  std::string literal() {
    skip();
    if (i_ < s_.size() && s_[i_] == '\'') {
      std::string v;
      ++i_;
      while (true) {
        if (i_ >= s_.size()) error("unterminated string");
        if (s_[i_] == '\'') {
          if (i_ + 1 < s_.size() && s_[i_ + 1] == '\'') { v += '\''; i_ += 2; continue; }
          ++i_;
          break;
        }
        v += s_[i_++];
      }
      return v;
    }
    std::string v;
    while (i_ < s_.size() && (std::isdigit(static_cast<unsigned char>(s_[i_])) || std::strchr("+-.eE", s_[i_]))) v += s_[i_++];
    if (v.empty()) error("expected a number or a 'string'");
    return v;
  }
  std::string prop(const std::string& name) const {
    return fes2_ ? "<fes:ValueReference>" + ows::xmlEscape(name) + "</fes:ValueReference>" : "<ogc:PropertyName>" + ows::xmlEscape(name) + "</ogc:PropertyName>";
  }
  std::string lit(const std::string& v) const { return "<" + p_ + "Literal>" + ows::xmlEscape(v) + "</" + p_ + "Literal>"; }
  std::string wrap(const std::string& op, const std::string& inner, const std::string& attrs = {}) const {
    return "<" + p_ + op + attrs + ">" + inner + "</" + p_ + op + ">";
  }
  std::string orExpr() {
    std::vector<std::string> parts{andExpr()};
    while (keyword("OR")) parts.push_back(andExpr());
    return parts.size() == 1 ? parts[0] : wrap("Or", join(parts, ""));
  }
  std::string andExpr() {
    std::vector<std::string> parts{notExpr()};
    while (keyword("AND")) parts.push_back(notExpr());
    return parts.size() == 1 ? parts[0] : wrap("And", join(parts, ""));
  }
  std::string notExpr() {
    if (keyword("NOT")) return wrap("Not", notExpr());
    if (symbol("(")) {
      std::string e = orExpr();
      if (!symbol(")")) error("expected ')'");
      return e;
    }
    return comparison();
  }
  std::string comparison() {
    const std::string name = ident();
    const std::string pn = prop(name);
    if (keyword("IS")) {
      const bool neg = keyword("NOT");
      if (!keyword("NULL")) error("expected NULL after IS");
      const std::string e = wrap("PropertyIsNull", pn);
      return neg ? wrap("Not", e) : e;
    }
    bool neg = keyword("NOT");
    if (keyword("LIKE")) {
      const std::string pat = literal();
      const std::string e = wrap("PropertyIsLike", pn + lit(pat), fes2_ ? " wildCard=\"%\" singleChar=\"_\" escapeChar=\"\\\"" : " wildCard=\"%\" singleChar=\"_\" escape=\"\\\"");
      return neg ? wrap("Not", e) : e;
    }
    if (keyword("BETWEEN")) {
      const std::string lo = literal();
      if (!keyword("AND")) error("expected AND in BETWEEN");
      const std::string hi = literal();
      const std::string e = wrap("PropertyIsBetween", pn + wrap("LowerBoundary", lit(lo)) + wrap("UpperBoundary", lit(hi)));
      return neg ? wrap("Not", e) : e;
    }
    if (keyword("IN")) {
      if (!symbol("(")) error("expected '(' after IN");
      std::vector<std::string> alts;
      do alts.push_back(wrap("PropertyIsEqualTo", pn + lit(literal())));
      while (symbol(","));
      if (!symbol(")")) error("expected ')' closing IN");
      const std::string e = alts.size() == 1 ? alts[0] : wrap("Or", join(alts, ""));
      return neg ? wrap("Not", e) : e;
    }
    if (neg) error("expected LIKE, BETWEEN or IN after NOT");
    static const std::vector<std::pair<const char*, const char*>> ops = {
        {"<>", "PropertyIsNotEqualTo"}, {"!=", "PropertyIsNotEqualTo"}, {"<=", "PropertyIsLessThanOrEqualTo"},
        {">=", "PropertyIsGreaterThanOrEqualTo"}, {"=", "PropertyIsEqualTo"}, {"<", "PropertyIsLessThan"},
        {">", "PropertyIsGreaterThan"}};
    for (const auto& [sym, op] : ops)
      if (symbol(sym)) return wrap(op, pn + lit(literal()));
    error("expected a comparison operator (=, <>, <, >, <=, >=, LIKE, IS NULL, BETWEEN, IN)");
  }

  std::string s_;
  bool fes2_;
  std::string p_;
  std::size_t i_ = 0;
};

std::string filterOpen(bool fes2) {
  return fes2 ? "<fes:Filter xmlns:fes=\"http://www.opengis.net/fes/2.0\" xmlns:gml=\"http://www.opengis.net/gml/3.2\">"
              : "<ogc:Filter xmlns:ogc=\"http://www.opengis.net/ogc\" xmlns:gml=\"http://www.opengis.net/gml\">";
}

}  // namespace

std::string whereToFilter(const std::string& where, bool fes2, const std::string& bboxXml) {
  std::string inner;
  if (!ows::trimmed(where).empty()) inner = WhereParser(where, fes2).parse();
  const std::string p = fes2 ? "fes:" : "ogc:";
  if (!bboxXml.empty()) inner = inner.empty() ? bboxXml : "<" + p + "And>" + bboxXml + inner + "</" + p + "And>";
  return filterOpen(fes2) + inner + (fes2 ? "</fes:Filter>" : "</ogc:Filter>");
}

}  // namespace tg::io
