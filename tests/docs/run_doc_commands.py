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
A command ending in `&` (a node started beside the next command, as a user would in a
shell) runs in the background; at the end of its block the runner waits for it, and it must
exit 0 by itself (it is killed and fails after the timeout, or when a command of its block
fails).
A ```python block runs as one script with the build tree's module on PYTHONPATH and must
exit 0. `<!-- doc-test file=PATH -->` before a block of any language (a CMakeLists.txt, a
source file) writes the block to PATH in the scratch folder for the commands after it.
`<!-- doc-test skip="REASON" -->` marks a block that is not run (an hour-long flight, a
command that would rebuild the checkout): the reason is required and printed; the page then
shows, and the test runs, a short equivalent block. A marker not followed by a fence is an
error, not a skipped block.

--check-marked FILE...: every ```sh block of the files is marked (run, written or skipped
with its reason), so that a command block cannot escape the test unseen; blocks whose
commands are all the project's scripts (scripts/test, which runs this test) are exempt.
"""
import argparse
import os
import re
import shutil
import signal
import subprocess
import sys

ATTR = r"\w+=(?:\"[^\"]*\"|[^\s\"]+)"
MARKER = re.compile(r"^<!--\s*doc-test(?P<attrs>(?:\s+" + ATTR + r")*)\s*-->\s*$")
FENCE = re.compile(r"^```(?P<lang>[\w+-]*)\s*$")
# A trailing `&` (not `&&`), before an optional comment: the command runs in the background.
BACKGROUND = re.compile(r"^(?P<command>.*?[^&])&\s*(?:#.*)?$")
KNOWN_ATTRS = ("exit", "file", "skip")
TIMEOUT_S = 600


class DocError(Exception):
    pass


def parse_attrs(text, where):
    attrs = {}
    for m in re.finditer(r"(\w+)=(?:\"([^\"]*)\"|([^\s\"]+))", text):
        key, value = m.group(1), m.group(2) if m.group(2) is not None else m.group(3)
        if key in attrs:
            raise DocError(f"{where}: doc-test attribute '{key}' given twice")
        attrs[key] = value
    unknown = set(attrs) - set(KNOWN_ATTRS)
    if unknown:
        raise DocError(f"{where}: unknown doc-test attribute(s) {sorted(unknown)} (known: {', '.join(KNOWN_ATTRS)})")
    if "skip" in attrs and not attrs["skip"].strip():
        raise DocError(f"{where}: skip needs its reason, skip=\"...\"")
    if len(set(attrs) & {"skip", "file"}) == 2 or ("exit" in attrs and len(attrs) > 1):
        raise DocError(f"{where}: exit, file and skip exclude each other")
    if "file" in attrs:
        path = os.path.normpath(attrs["file"])
        if os.path.isabs(path) or path.startswith(".."):
            raise DocError(f"{where}: file={attrs['file']} must stay inside the scratch folder")
        attrs["file"] = path
    if "exit" in attrs and not re.fullmatch(r"\d+", attrs["exit"]):
        raise DocError(f"{where}: exit={attrs['exit']} must be an exit code")
    return attrs


def parse_blocks(text, name):
    """The marked blocks as dicts: line (1-based, of the fence), lang, exit, skip (the reason or
    None), file (the path or None), commands."""
    lines = text.splitlines()
    blocks = []
    i = 0
    while i < len(lines):
        m = MARKER.match(lines[i])
        if not m:
            if lines[i].lstrip().startswith("<!--") and "doc-test" in lines[i]:
                raise DocError(f"{name}:{i + 1}: malformed doc-test marker: {lines[i].strip()}")
            i += 1
            continue
        attrs = parse_attrs(m.group("attrs"), f"{name}:{i + 1}")
        fence = FENCE.match(lines[i + 1]) if i + 1 < len(lines) else None
        if not fence or ("file" not in attrs and fence.group("lang") not in ("sh", "python")):
            raise DocError(f"{name}:{i + 1}: a doc-test marker must be followed by a ```sh or ```python fence "
                           "(any fence with file=)")
        start = i + 2
        end = start
        while end < len(lines) and not FENCE.match(lines[end]):
            end += 1
        if end == len(lines):
            raise DocError(f"{name}:{i + 2}: the fenced block is not closed")
        body = lines[start:end]
        lang = fence.group("lang")
        if "file" in attrs:
            commands = [(start + 1, "\n".join(body) + "\n")]
        elif lang == "sh":
            commands = split_commands(body, start + 1)
        else:
            commands = [(start + 1, "\n".join(body) + "\n")]
        blocks.append({"line": i + 2, "lang": lang, "exit": int(attrs.get("exit", 0)), "skip": attrs.get("skip"),
                       "file": attrs.get("file"), "commands": commands})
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


def unmarked_blocks(text, name):
    """Lines of the ```sh fences without a marker, but for blocks of the project's scripts only."""
    lines = text.splitlines()
    found = []
    i = 0
    while i < len(lines):
        fence = FENCE.match(lines[i])
        if not fence:
            i += 1
            continue
        end = i + 1
        while end < len(lines) and not FENCE.match(lines[end]):
            end += 1
        marked = i > 0 and MARKER.match(lines[i - 1])
        if fence.group("lang") == "sh" and not marked:
            commands = [c for _, c in split_commands(lines[i + 1:end], i + 2)]
            if not all(c.startswith("scripts/") for c in commands):
                found.append(f"{name}:{i + 1}")
        i = end + 1
    return found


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


def private_cyclone_config(pid):
    """The pages' flights on a DDS network of their own: loopback only (unicast discovery with
    participant indices, as the runtime tests have it) on a port range chosen by the process id
    (the base of domain 0; a `--domain N` of a page adds 250 N), so that a page flying the
    default domain and partition meets neither another checkout's suite running at the same
    time on this host nor anything on the network."""
    base = 10000 + (pid % 40) * 500  # below the ephemeral ports (32768 on)
    return ("<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/>"
            "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery>"
            f"<Ports><Base>{base}</Base></Ports>"
            "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>"
            "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>")


def stop_group(proc):
    """Ends a background command and everything it started (its own process group)."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=5)
            return
        except subprocess.TimeoutExpired:
            continue


def tail_of(text):
    return "    " + "\n    ".join(text.splitlines()[-40:])


class BlockRunner:
    """Runs the commands of one file's blocks in its scratch folder; counts failures."""

    def __init__(self, name, scratch, cwd, env, args):
        self.name, self.scratch, self.cwd, self.env, self.args = name, scratch, cwd, env, args
        self.failures = 0
        self.count = 0
        self.skipped = 0

    def report(self, ok, line, shown, code, expected, out):
        print(f"{'ok  ' if ok else 'FAIL'} {self.name}:{line}: {shown} (exit {code}, expected {expected})")
        if not ok:
            self.failures += 1
            print(tail_of(out))

    def run_foreground(self, argv, timeout_s):
        try:
            r = subprocess.run(argv, cwd=self.cwd, env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               timeout=timeout_s)
            return r.returncode, r.stdout.decode(errors="replace")
        except subprocess.TimeoutExpired as e:
            return "timeout", (e.stdout or b"").decode(errors="replace")

    def start_background(self, line, command):
        log = open(os.path.join(self.scratch, f"background_{line}.log"), "w+b")
        proc = subprocess.Popen(["bash", "-c", command], cwd=self.cwd, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        return {"line": line, "command": command, "proc": proc, "log": log}

    def finish_background(self, jobs, failed):
        """Waits for the block's background commands (they must end by themselves, exit 0)."""
        for job in jobs:
            proc = job["proc"]
            if failed:
                code = proc.poll()
                if code is None:
                    stop_group(proc)
                    code = "killed: a command of its block failed"
            else:
                try:
                    code = proc.wait(timeout=TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    stop_group(proc)
                    code = "timeout"
            job["log"].seek(0)
            out = job["log"].read().decode(errors="replace")
            job["log"].close()
            self.report(code == 0, job["line"], job["command"] + " &", code, 0, out)

    def run_block(self, block):
        if block["skip"] is not None:
            self.skipped += len(block["commands"])
            for line, command in block["commands"]:
                print(f"skip {self.name}:{line}: {command} (not run: {block['skip']})")
            return
        if block["file"] is not None:
            line, text = block["commands"][0]
            path = os.path.join(self.cwd, block["file"])
            os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
            with open(path, "w") as f:
                f.write(text)
            self.count += 1
            print(f"ok   {self.name}:{line}: wrote {block['file']} ({len(text.splitlines())} lines)")
            return
        jobs = []
        failed = False
        try:
            for line, command in block["commands"]:
                self.count += 1
                background = BACKGROUND.match(command) if block["lang"] == "sh" else None
                if background:
                    jobs.append(self.start_background(line, background.group("command").strip()))
                    continue
                if block["lang"] == "sh":
                    argv, shown = ["bash", "-c", command], command
                else:
                    script = os.path.join(self.scratch, f"block_{line}.py")
                    with open(script, "w") as f:
                        f.write(command)
                    argv, shown = [self.args.python, script], f"python block ({len(command.splitlines())} lines)"
                code, out = self.run_foreground(argv, TIMEOUT_S)
                ok = code == block["exit"]
                self.report(ok, line, shown, code, block["exit"], out)
                failed = failed or not ok
        finally:
            self.finish_background(jobs, failed)


def run_blocks(doc, blocks, args):
    name = os.path.relpath(doc, args.source)
    scratch = os.path.join(args.scratch, re.sub(r"[^A-Za-z0-9]+", "_", name))
    cwd = prepare_scratch(scratch, args)
    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([args.bin, os.path.join(scratch, "bin"), env.get("PATH", "")])
    env["PYTHONPATH"] = args.python_path + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["MPLBACKEND"] = "Agg"
    env["CYCLONEDDS_URI"] = private_cyclone_config(os.getpid())
    runner = BlockRunner(name, scratch, cwd, env, args)
    for block in blocks:
        runner.run_block(block)
    print(f"{name}: {runner.count} command(s) run, {runner.failures} failed, {runner.skipped} not run (skip)")
    if runner.failures == 0:
        shutil.rmtree(scratch, ignore_errors=True)
    return runner.failures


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
sdtk run controller --duration 2 &   # beside the next one
sdtk run plant && echo done
```
<!-- doc-test exit=2 -->
```sh
sdtk care --problem missing.yaml
```
<!-- doc-test skip="an hour long: the block above is its short form" -->
```sh
sdtk bench soak
```
<!-- doc-test file=consumer/CMakeLists.txt -->
```cmake
project(consumer CXX)
```
"""


def self_test():
    blocks = parse_blocks(SAMPLE, "sample")
    assert len(blocks) == 4, blocks
    assert blocks[0]["commands"] == [(7, "sdtk lqr      --rho 1   # comment"), (11, "sdtk h2"),
                                     (12, "sdtk run controller --duration 2 &   # beside the next one"),
                                     (13, "sdtk run plant && echo done")], blocks[0]
    background = [BACKGROUND.match(c) for _, c in blocks[0]["commands"]]
    assert [bool(b) for b in background] == [False, False, True, False], background
    assert background[2].group("command").strip() == "sdtk run controller --duration 2", background[2]
    assert blocks[0]["exit"] == 0 and blocks[1]["exit"] == 2
    assert blocks[2]["skip"] == "an hour long: the block above is its short form", blocks[2]
    assert blocks[3]["file"] == "consumer/CMakeLists.txt" and blocks[3]["commands"] == [(25, "project(consumer CXX)\n")]
    assert unmarked_blocks(SAMPLE, "sample") == ["sample:2"], unmarked_blocks(SAMPLE, "sample")
    assert unmarked_blocks("```sh\nscripts/test   # all\nscripts/demo\n```\n", "s") == []
    for bad, why in [("<!-- doc-test -->\ntext\n", "followed by"), ("<!-- doc-test -->\n```sh\nx\n", "not closed"),
                     ("<!-- doc-test exits=1 -->\n```sh\nx\n```\n", "unknown doc-test attribute"),
                     ("<!-- doc-test skip=\"\" -->\n```sh\nx\n```\n", "needs its reason"),
                     ("<!-- doc-test skip=\"why\" exit=2 -->\n```sh\nx\n```\n", "exclude each other"),
                     ("<!-- doc-test file=../x.txt -->\n```cmake\nx\n```\n", "inside the scratch folder"),
                     ("<!-- doc-test file=/tmp/x.txt -->\n```cmake\nx\n```\n", "inside the scratch folder"),
                     ("<!-- doc-test -->\n```cmake\nx\n```\n", "followed by"),
                     ("<!-- doc-test exit=1 exit=2 -->\n```sh\nx\n```\n", "given twice"),
                     ("<!-- doc-test skip=no reason -->\n```sh\nx\n```\n", "malformed")]:
        try:
            parse_blocks(bad, "bad")
        except DocError as e:
            assert why in str(e), e
        else:
            raise AssertionError(f"not refused: {bad!r}")
    print("marker parser: ok")
    return 0


def check_marked(docs, source):
    found = []
    for doc in docs:
        with open(doc, encoding="utf-8") as f:
            text = f.read()
        name = os.path.relpath(doc, source) if source else doc
        parse_blocks(text, name)  # a malformed marker fails here too
        found += unmarked_blocks(text, name)
    for where in found:
        print(f"{where}: a ```sh block without a doc-test marker (run it, or skip=\"reason\" and show a short form)")
    print(f"{len(docs)} file(s), {len(found)} unmarked command block(s)")
    return 1 if found else 0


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
    p.add_argument("--check-marked", action="store_true", help="only check that every command block is marked")
    args = p.parse_args()
    if args.self_test:
        return self_test()
    if args.check_marked:
        return check_marked(args.docs, args.source)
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
