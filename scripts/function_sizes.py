#!/usr/bin/env python3
"""Lists the functions of the libraries whose body spans more than --max lines.

A function's length is counted as clang-tidy's readability-function-size counts it
(LineThreshold): the line of its closing brace minus the line of its opening brace, comments
and blank lines included; a lambda is counted with the function around it (and a lambda at
namespace scope as a function of its own). The scan is lexical (comments, strings and
preprocessor lines removed, braces matched), so it needs no compile database and runs in well
under a second; scripts/function_sizes.py --self-test checks it on a few shapes, and
`clang-tidy-14 -checks=-*,readability-function-size
-config="{CheckOptions: [{key: readability-function-size.LineThreshold, value: 120}]}"`
gives the same offenders (docs/testing.md).

Usage: function_sizes.py [--max N] [--list] DIR...   (exit 1 when a function is longer)
"""
import argparse
import pathlib
import re
import sys

TRAILER = re.compile(
    r"^(\s*(const|noexcept(\s*\([^)]*\))?|override|final|mutable|volatile|&&|&|->\s*[\w:<>,\s*&]+|"
    r"requires\b.*))*\s*$",
    re.S,
)
KEYWORD_END = re.compile(r"\b(const|noexcept|override|final|mutable|volatile)\s*$")
SCOPE = re.compile(r"\b(namespace|class|struct|union|enum)\b|extern\s*$")


def strip(text):
    """The text with comments, string/char literals and preprocessor lines blanked (newlines kept)."""
    out = []
    i, n = 0, len(text)
    line_start = True
    while i < n:
        c = text[i]
        if line_start and c == "#":  # a preprocessor line, with its continuations
            while i < n and not (text[i] == "\n" and text[i - 1] != "\\"):
                out.append("\n" if text[i] == "\n" else " ")
                i += 1
            continue
        if c == "\n":
            line_start = True
            out.append(c)
            i += 1
            continue
        if not c.isspace():
            line_start = False
        if text.startswith("//", i):
            while i < n and text[i] != "\n":
                out.append(" ")
                i += 1
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c == "R" and text.startswith('R"', i) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            m = re.match(r'R"([^(\s]*)\(', text[i:])
            end = text.find(")" + m.group(1) + '"', i) if m else -1
            j = n if end < 0 else end + len(m.group(1)) + 2
            out.append('""' + re.sub(r"[^\n]", " ", text[i + 2 : j]))
            i = j
        elif c in "\"'":
            if c == "'" and i > 0 and text[i - 1].isalnum() and text[i + 1 : i + 2].isalnum():
                out.append(" ")  # a digit separator (1'000)
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + " " * (j - i - 1) + c)
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(text):
    """(name, first line, lines) of every function body in `text` (C++ source)."""
    s = strip(text)
    line_of = [0] * (len(s) + 1)
    line = 1
    for k, ch in enumerate(s):
        line_of[k] = line
        if ch == "\n":
            line += 1
    found = []
    stmt_start = 0

    def match(i):  # index of the brace closing the one at i
        depth = 0
        for j in range(i, len(s)):
            if s[j] == "{":
                depth += 1
            elif s[j] == "}":
                depth -= 1
                if depth == 0:
                    return j
        return len(s) - 1

    i = 0
    while i < len(s):
        ch = s[i]
        if ch in ";}":
            stmt_start = i + 1
        elif ch == "{":
            stmt = s[stmt_start:i]
            close = stmt.rfind(")")
            if re.search(r"\)\s*:", stmt) and re.search(r"\w\s*$", stmt) and not KEYWORD_END.search(stmt):
                i = match(i)  # a brace initializer in a constructor's member list: the statement goes on
            elif close >= 0 and TRAILER.match(stmt[close + 1 :]) or re.search(r"\)\s*:\s*[\w:]+\s*[({]", stmt):
                end = match(i)
                head = " ".join(stmt.split())
                name = re.search(r"([\w:~<>=!+\-*/\[\]]+)\s*\(", head)
                found.append((name.group(1) if name else head[:60], line_of[i], line_of[end] - line_of[i]))
                i = end
                stmt_start = end + 1
            elif SCOPE.search(stmt.split("=")[0]) and "=" not in stmt:
                stmt_start = i + 1  # namespace / class body: scan inside it
            else:
                i = match(i)  # an initializer
                stmt_start = i + 1
        i += 1
    return found


def self_test():
    src = '''
namespace a {
// a comment with a { brace
struct S {
  int f() const { return 1; }
  S() : x_(1), y_{2} {
    const char* s = "}";
  }
  int x_, y_;
};
constexpr int kTable[] = {1, 2, 3};
auto g(int x) -> int {
  auto l = [](int y) {
    return y;
  };
  return l(x);
}
}  // namespace a
TEST_CASE("name {", "[tag]") {
  CHECK(1 == 1);
}
'''
    got = [(n, l) for n, _, l in functions(src)]
    want = [("f", 0), ("S", 2), ("g", 5), ("TEST_CASE", 2)]
    if got != want:
        print(f"function_sizes self-test: got {got}, want {want}")
        return 1
    print("function_sizes self-test: ok")
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[1])
    ap.add_argument("--max", type=int, default=120, help="longest allowed body, lines (default 120)")
    ap.add_argument("--list", action="store_true", help="print every function over half of --max too")
    ap.add_argument("--self-test", action="store_true")
    ap.add_argument("dirs", nargs="*")
    a = ap.parse_args()
    if a.self_test:
        return self_test()
    over = []
    for d in a.dirs:
        for p in sorted(pathlib.Path(d).rglob("*")):
            if p.suffix not in (".cpp", ".h", ".hpp", ".cc") or not p.is_file():
                continue
            for name, first, lines in functions(p.read_text(errors="replace")):
                if lines > a.max:
                    over.append((lines, f"{p}:{first}: {name} has {lines} lines (more than {a.max})"))
                elif a.list and lines > a.max // 2:
                    print(f"{p}:{first}: {name} {lines} lines")
    for _, msg in sorted(over, reverse=True):
        print(msg)
    if over:
        print(f"{len(over)} function(s) longer than {a.max} lines: split them into named stages")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
