#!/usr/bin/env python3
"""The headers' citations against docs/references.md: every key cited ([Key] or [Key, place])
is defined there, and no thesis equation number "(3.16)" ... "(6.2)" stands in a header comment
without its key ([Thesis, (3.16)])."""
import argparse
import pathlib
import re
import sys

PARTS = ["model", "synthesis", "discretize", "identify", "runtime", "lab"]
CITE = re.compile(r"\[([A-Z][A-Za-z]*[0-9]*)(?:, [^\]]+)?\]")
EQUATION = re.compile(r"\([3-6]\.\d+\)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--source", required=True)
    root = pathlib.Path(ap.parse_args().source)
    keys = set(re.findall(r"\*\*\[([A-Za-z0-9]+)\]\*\*", (root / "docs/references.md").read_text()))
    problems = []
    for part in PARTS:
        for header in sorted((root / part).rglob("*.h")):
            for number, line in enumerate(header.read_text().splitlines(), 1):
                at = line.find("//")
                if at < 0 or line.lstrip().startswith("#include"):
                    continue
                comment = line[at:]
                where = f"{header.relative_to(root)}:{number}"
                for key in CITE.findall(comment):
                    # Matrix and index brackets ([X, Y], [A B]) are not keys: keys name a work.
                    if re.fullmatch(r"[A-Z][a-z]+[A-Za-z]*[0-9]{4}|[A-Z]{2,}[0-9]{0,4}|Thesis|Ceres|SLICOT", key) and key not in keys:
                        problems.append(f"{where}: [{key}] is not in docs/references.md")
                uncited = EQUATION.sub("", re.sub(r"\[Thesis, [^\]]*\]", "", comment))
                if uncited != re.sub(r"\[Thesis, [^\]]*\]", "", comment):
                    problems.append(f"{where}: a thesis equation without its key (write [Thesis, (N.M)]): {comment.strip()}")
    for p in problems:
        print(p)
    print(f"{len(keys)} keys, {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
