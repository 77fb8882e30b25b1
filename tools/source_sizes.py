#!/usr/bin/env python3
"""Sizes of the C++ sources: files over MAX_FILE lines and functions over MAX_FUNCTION lines.

Usage: source_sizes.py [--max-function N] [--max-file N] [--top K] DIR...

Prints every offender (file:line, name, lines) and exits 1 when there is one; --top K also
lists the K longest functions. A function is a brace block at namespace or class scope whose
header ends in a parameter list (optionally followed by const/noexcept/override/-> type or a
constructor's initialiser list); lambdas and local classes count towards the function that holds
them. Comments, string and character literals (raw strings included) are skipped, so braces
inside them do not count. The limits are the architecture's (docs/architecture.md).
"""
import argparse
import pathlib
import re
import sys


def strip(text):
    """Text with comments and literals replaced by spaces (newlines kept, so lines still count)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == "R" and text.startswith('R"', i) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            k = text.find("(", i + 2)
            delim = text[i + 2:k]
            end = text.find(")" + delim + '"', k)
            j = n if end < 0 else end + len(delim) + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c in "\"'":
            # a digit separator (1'000'000) is not a character literal
            if c == "'" and i > 0 and text[i - 1].isalnum() and i + 1 < n and text[i + 1].isalnum() and text[i - 1].isdigit():
                out.append(" ")
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


def scope_kind(header):
    h = " ".join(header.split())
    # a preprocessor line before the header is not part of it
    h = re.sub(r"^#.*$", "", h)
    if re.search(r"\bnamespace\b", h) or re.match(r'^extern\s*$', h):
        return "ns"
    if re.search(r"\b(class|struct|union|enum)\b", h) and "(" not in h.split(":")[0]:
        return "class"
    if h.endswith("=") or re.search(r"=\s*$", h) or h.endswith(","):
        return "other"
    core = re.sub(r"\s*->\s*[\w:<>,\s*&]+$", "", h)
    core = re.sub(r"\b(const|noexcept|override|final|mutable)\b\s*", "", core).strip()
    if core.endswith(")"):
        return "func"
    if re.search(r"\)\s*:\s*", h):  # constructor with an initialiser list
        return "func"
    return "other"


def functions(path):
    raw = path.read_text(encoding="utf-8", errors="replace")
    text = strip(raw)
    lines_at = [0]
    for ch in text:
        lines_at.append(lines_at[-1] + (ch == "\n"))
    stack = []  # (kind, start offset, name)
    header_start = 0
    found = []
    for i, c in enumerate(text):
        if c in ";}{":
            if c == "{":
                inside = any(k in ("func", "other") for k, _, _ in stack)
                header = text[header_start:i]
                if inside:
                    kind = "other"
                else:
                    # skip preprocessor lines in the header
                    header = "\n".join(l for l in header.split("\n") if not l.strip().startswith("#"))
                    kind = scope_kind(header)
                name = ""
                if kind == "func":
                    m = re.search(r"([~\w:]+(?:<[^()]*>)?)\s*\(", header)
                    name = m.group(1) if m else "?"
                start = header_start + (len(text[header_start:i]) - len(text[header_start:i].lstrip()))
                stack.append((kind, start, name))
            elif c == "}" and stack:
                kind, start, name = stack.pop()
                if kind == "func":
                    found.append((name, lines_at[start] + 1, lines_at[i] - lines_at[start] + 1))
            header_start = i + 1
        elif c == ":" and not stack or (c == ":" and stack and stack[-1][0] == "class"):
            # access specifiers (public:) end a header inside a class
            if text[max(0, i - 10):i].strip().endswith(("public", "private", "protected")) and text[i + 1:i + 2] != ":":
                header_start = i + 1
    return found, raw.count("\n") + (0 if raw.endswith("\n") else 1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-function", type=int, default=150)
    ap.add_argument("--max-file", type=int, default=800)
    ap.add_argument("--top", type=int, default=0)
    ap.add_argument("dirs", nargs="+")
    a = ap.parse_args()
    bad = []
    every = []
    for d in a.dirs:
        for p in sorted(pathlib.Path(d).rglob("*")):
            if p.suffix not in (".cpp", ".hpp", ".h", ".cc"):
                continue
            fns, nlines = functions(p)
            if nlines > a.max_file:
                bad.append(f"{p}: file has {nlines} lines (limit {a.max_file})")
            for name, line, length in fns:
                every.append((length, f"{p}:{line}", name))
                if length > a.max_function:
                    bad.append(f"{p}:{line}: function {name} has {length} lines (limit {a.max_function})")
    if a.top:
        for length, where, name in sorted(every, reverse=True)[: a.top]:
            print(f"{length:5d}  {where}  {name}")
    for b in bad:
        print(b)
    if bad:
        print(f"{len(bad)} over the limits", file=sys.stderr)
        return 1
    print(f"sizes ok: {len(every)} functions, none over {a.max_function} lines; no file over {a.max_file} lines")
    return 0


if __name__ == "__main__":
    sys.exit(main())
