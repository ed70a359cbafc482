#!/usr/bin/env python3
"""Checks that sdtk's C and C++ sources are formatted by .clang-format (clang-format 14).

Usage: check_format.py [--clang-format PROGRAM] [--fix] DIR...
Every *.h, *.hpp, *.c, *.cpp under the folders given is checked in one clang-format call
(--dry-run -Werror); exit 1 with the files and first differing lines when one is not
formatted, 2 when clang-format is missing. --fix formats them in place instead.
"""
import argparse
import pathlib
import shutil
import subprocess
import sys

SUFFIXES = {".h", ".hpp", ".c", ".cpp"}


def sources(dirs):
    for d in dirs:
        for p in sorted(pathlib.Path(d).rglob("*")):
            if p.suffix in SUFFIXES and p.is_file():
                yield str(p)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clang-format", default="clang-format-14")
    ap.add_argument("--fix", action="store_true", help="format the files in place")
    ap.add_argument("dirs", nargs="+")
    a = ap.parse_args()
    program = shutil.which(a.clang_format)
    if not program:
        print(f"check_format: {a.clang_format} not found (Debian: clang-format-14)", file=sys.stderr)
        return 2
    files = list(sources(a.dirs))
    if not files:
        print(f"check_format: no sources under {' '.join(a.dirs)}", file=sys.stderr)
        return 2
    if a.fix:
        subprocess.run([program, "-i", "--style=file", *files], check=True)
        print(f"formatted {len(files)} files")
        return 0
    r = subprocess.run([program, "--dry-run", "-Werror", "--style=file", *files], capture_output=True, text=True)
    if r.returncode != 0:
        bad = sorted({line.split(":", 1)[0] for line in r.stderr.splitlines() if ": error:" in line})
        print(f"{len(bad)} of {len(files)} files not formatted by .clang-format "
              f"(fix: scripts/check_format.py --fix {' '.join(a.dirs)}):", file=sys.stderr)
        for f in bad:
            print(f"  {f}", file=sys.stderr)
        print("\n".join(r.stderr.splitlines()[:40]), file=sys.stderr)
        return 1
    print(f"{len(files)} files formatted by .clang-format")
    return 0


if __name__ == "__main__":
    sys.exit(main())
