#!/usr/bin/env python3
"""Runs the marked command blocks of Markdown files, so that the documentation cannot drift.

A block is marked by an HTML comment on the line before its opening fence:

    <!-- doc-test -->
    ```sh
    sdtk lqr --rho 1 --json
    ```

Every command of a ```sh block (a line; a trailing backslash continues it; a leading "$ "
prompt is dropped; blank and comment lines are skipped) runs with bash in a scratch copy of
the checkout's layout (examples/ and ../shared are there, read-only links; files a command
writes stay in the scratch folder), in order, so a later command can use an earlier one's
output (build/ is the build tree, `sdtk` and `python3` are the built program and the
interpreter of the Python module). Each must exit 0, or the code given by the marker, `<!-- doc-test exit=2 -->`.
A ```python block runs as one script with the build tree's module on PYTHONPATH and must
exit 0. A marker not followed by a fence is an error, not a skipped block.
"""
import argparse
import os
import re
import shutil
import subprocess
import sys

MARKER = re.compile(r"^<!--\s*doc-test(?P<attrs>(?:\s+\w+=\S+)*)\s*-->\s*$")
FENCE = re.compile(r"^```(?P<lang>\w*)\s*$")
TIMEOUT_S = 600


class DocError(Exception):
    pass


def parse_blocks(text, name):
    """The marked blocks as dicts: line (1-based, of the fence), lang, exit, commands."""
    lines = text.splitlines()
    blocks = []
    i = 0
    while i < len(lines):
        m = MARKER.match(lines[i])
        if not m:
            i += 1
            continue
        attrs = dict(a.split("=", 1) for a in m.group("attrs").split())
        unknown = set(attrs) - {"exit"}
        if unknown:
            raise DocError(f"{name}:{i + 1}: unknown doc-test attribute(s) {sorted(unknown)} (known: exit)")
        fence = FENCE.match(lines[i + 1]) if i + 1 < len(lines) else None
        if not fence or fence.group("lang") not in ("sh", "python"):
            raise DocError(f"{name}:{i + 1}: a doc-test marker must be followed by a ```sh or ```python fence")
        start = i + 2
        end = start
        while end < len(lines) and not FENCE.match(lines[end]):
            end += 1
        if end == len(lines):
            raise DocError(f"{name}:{i + 2}: the fenced block is not closed")
        body = lines[start:end]
        lang = fence.group("lang")
        commands = split_commands(body, start + 1) if lang == "sh" else [(start + 1, "\n".join(body) + "\n")]
        blocks.append({"line": i + 2, "lang": lang, "exit": int(attrs.get("exit", 0)), "commands": commands})
        i = end + 1
    return blocks


def split_commands(body, first_line):
    """(line, command) pairs of a shell block."""
    commands = []
    pending, pending_line = "", None
    for offset, raw in enumerate(body):
        line = raw.rstrip()
        if pending_line is None:
            stripped = line.lstrip()
            if not stripped or stripped.startswith("#"):
                continue
            if stripped.startswith("$ "):
                line = stripped[2:]
            pending_line = first_line + offset
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        commands.append((pending_line, (pending + line).strip()))
        pending, pending_line = "", None
    if pending_line is not None:
        commands.append((pending_line, pending.strip()))
    return commands


def prepare_scratch(scratch, args):
    """scratch/checkout (the working folder) with examples/ and build/ linked, scratch/shared ->
    the shared folder, and scratch/bin/python3 -> the interpreter the module was built for."""
    shutil.rmtree(scratch, ignore_errors=True)
    checkout = os.path.join(scratch, "checkout")
    os.makedirs(checkout)
    os.makedirs(os.path.join(scratch, "bin"))
    os.symlink(os.path.abspath(os.path.join(args.source, "examples")), os.path.join(checkout, "examples"))
    if args.build:
        os.symlink(os.path.abspath(args.build), os.path.join(checkout, "build"))
    if args.shared and os.path.isdir(args.shared):
        os.symlink(os.path.abspath(args.shared), os.path.join(scratch, "shared"))
    os.symlink(args.python, os.path.join(scratch, "bin", "python3"))
    return checkout


def run_blocks(doc, blocks, args):
    name = os.path.relpath(doc, args.source)
    scratch = os.path.join(args.scratch, re.sub(r"[^A-Za-z0-9]+", "_", name))
    cwd = prepare_scratch(scratch, args)
    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([args.bin, os.path.join(scratch, "bin"), env.get("PATH", "")])
    env["PYTHONPATH"] = args.python_path + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["MPLBACKEND"] = "Agg"
    failures = 0
    count = 0
    for block in blocks:
        for line, command in block["commands"]:
            count += 1
            if block["lang"] == "sh":
                argv = ["bash", "-c", command]
                shown = command
            else:
                script = os.path.join(scratch, f"block_{line}.py")
                with open(script, "w") as f:
                    f.write(command)
                argv = [args.python, script]
                shown = f"python block ({len(command.splitlines())} lines)"
            try:
                r = subprocess.run(argv, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                   timeout=TIMEOUT_S)
                code, out = r.returncode, r.stdout.decode(errors="replace")
            except subprocess.TimeoutExpired as e:
                code, out = "timeout", (e.stdout or b"").decode(errors="replace")
            ok = code == block["exit"]
            print(f"{'ok  ' if ok else 'FAIL'} {name}:{line}: {shown} (exit {code}, expected {block['exit']})")
            if not ok:
                failures += 1
                tail = out.splitlines()[-40:]
                print("    " + "\n    ".join(tail))
    print(f"{name}: {count} command(s), {failures} failed")
    if failures == 0:
        shutil.rmtree(scratch, ignore_errors=True)
    return failures


SAMPLE = """intro
```sh
not marked: never run
```
<!-- doc-test -->
```sh
$ sdtk lqr \\
    --rho 1   # comment
# a comment line

sdtk h2
```
<!-- doc-test exit=2 -->
```sh
sdtk care --problem missing.yaml
```
"""


def self_test():
    blocks = parse_blocks(SAMPLE, "sample")
    assert len(blocks) == 2, blocks
    assert blocks[0]["commands"] == [(7, "sdtk lqr      --rho 1   # comment"), (11, "sdtk h2")], blocks[0]
    assert blocks[0]["exit"] == 0 and blocks[1]["exit"] == 2
    for bad, why in [("<!-- doc-test -->\ntext\n", "followed by"), ("<!-- doc-test -->\n```sh\nx\n", "not closed"),
                     ("<!-- doc-test exits=1 -->\n```sh\nx\n```\n", "unknown doc-test attribute")]:
        try:
            parse_blocks(bad, "bad")
        except DocError as e:
            assert why in str(e), e
        else:
            raise AssertionError(f"not refused: {bad!r}")
    print("marker parser: ok")
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("docs", nargs="*")
    p.add_argument("--source")
    p.add_argument("--shared")
    p.add_argument("--bin", help="folder of the sdtk program")
    p.add_argument("--build", help="the build tree, linked as build/ in the scratch folder")
    p.add_argument("--python-path", default="", help="folder holding the sdtk Python package")
    p.add_argument("--python", default=sys.executable)
    p.add_argument("--scratch")
    p.add_argument("--self-test", action="store_true")
    args = p.parse_args()
    if args.self_test:
        return self_test()
    failures = 0
    for doc in args.docs:
        with open(doc, encoding="utf-8") as f:
            blocks = parse_blocks(f.read(), os.path.relpath(doc, args.source))
        if not blocks:
            raise DocError(f"{doc}: no marked block")
        failures += run_blocks(doc, blocks, args)
    return 1 if failures else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except DocError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
