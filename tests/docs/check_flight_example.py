#!/usr/bin/env python3
"""examples/flight/ (the checked-in flight file with its six loop files, commented) is what the
program composes now: `sdtk run demo --save-flight` into a scratch folder, then both flight files
and every loop file they name compared as YAML documents (comments are not part of them): the
same keys, the same strings (loop file names, provenance), numbers to 1e-9 relative
(|a - b| <= 1e-9 max(1, |b|); both are written with 17 digits, so only another design, not
rounding, moves them). That the program reads the example is shown by the pages that fly it
(docs/runtime.md); this shows it has not drifted from the design.

--write makes the example: the program's files with the comments below added (a comment
before each section and key, a header saying how the file was made), so regenerating after a
deliberate change of the design is one command and the comments cannot be lost on the way.
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

import yaml

from run_doc_commands import private_cyclone_config

REL_TOL = 1e-9
REGENERATE = "tests/docs/check_flight_example.py --write --sdtk build/apps/sdtk --example examples/flight/flight.yaml"

HEADER = """\
# A cascade flight file: the demo's cascade of thesis section 5.6 as `sdtk run demo` flies it,
# composed by sdtk::lab for the defaults (attitude node at 500 Hz on the vehicle, position node at
# 100 Hz on motion capture, LQR pitch and roll, Table 3.1 parameters). Written by `sdtk run demo
# --lockstep --duration 0.2 --save-flight` with these comments added, both by
# `tests/docs/check_flight_example.py --write` (regenerate with it when the design changes: the
# test `docs: examples/flight is what sdtk run demo --save-flight writes` fails until then).
# Used by: sdtk run attitude|position --flight, sdtk run plant --structure cascade --flight,
# sdtk run demo --flight, sdtk plot-flight --flight (docs/runtime.md). Unknown or duplicate keys,
# a loop of the wrong period or size are refused with the file, key and line (exit 2).
"""

# (indent, key) -> the comment written before that line of the program's flight file.
COMMENTS = {
    (0, "inner_rate_hz"): "Hz: the attitude node (on board, the IMU channels); its loops have Ts = 1 / this",
    (0, "outer_rate_hz"): "Hz: the position node (motion capture); the inner rate is a whole multiple of it",
    (0, "loops"): "Discrete controller files (Ak, Bk, Ck, Dk, Ts, provenance), relative to this file, one per loop:\n"
                  "pitch, roll read [angle, rate, v] - [angle_ref, 0, 0] and write u_theta, u_phi; yaw reads\n"
                  "[psi, psi'] and writes u_psi; x, y read X - X_ref, Y - Y_ref and write theta_ref, phi_ref (rad);\n"
                  "altitude reads Z - Z_ref and writes u_z - hover (PWM)",
    (0, "compensation"): "Optional: the delay compensation models (x+ = A x + B u, y = C x; L the observer gain, which\n"
                         "may be left out when C = I): a late sample is propagated to now by its age, up to\n"
                         "fallback.max_age_s",
    (2, "attitude"): "at the inner rate: [u_theta, u_phi, u_psi] in, the 8 IMU channels out",
    (2, "position"): "at the outer rate: [theta_ref, phi_ref, u_z - hover] in, [X, Y, Z] out",
    (0, "limits"): "rad: |theta_ref| and |phi_ref| at most tilt_rad",
    (0, "fallback"): "When data stops (docs/runtime.md, Degradation); watchdog_s and leveller_s are the vehicle's",
    (2, "hold_s"): "s: position data lost: the last attitude set-point held this long",
    (2, "level_s"): "s: then level hover at the dead-reckoned position this long",
    (2, "descent_rate_m_s"): "m/s: then descend at this rate",
    (2, "max_age_s"): "s: a late sample is compensated up to this age, then stale",
    (2, "watchdog_s"): "s: the vehicle stops the flight after this long without a command",
    (2, "leveller_s"): "s: the vehicle's own leveller flies after this long without a command",
    (2, "brake_gain_1_s"): "1/s: the attitude node without set-points brakes its velocity at this rate",
    (2, "rejoin_s"): "s: a (re)started position node ramps its reference to the schedule over this",
}
LOOP_HEADER = """\
# The {loop} loop of flight.yaml beside it (a discrete controller file, written with it by
# `sdtk run demo --save-flight`; see its header). provenance says how sdtk::lab designed it.
"""


def differences(a, b, where):
    """Where the documents a (example) and b (composed) differ, as lines."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{where}: key '{k}' only in the example" for k in a if k not in b]
        out += [f"{where}: key '{k}' only in the composed file" for k in b if k not in a]
        for k in a:
            if k in b:
                out += differences(a[k], b[k], f"{where}.{k}")
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: {len(a)} entries in the example, {len(b)} composed"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{where}[{i}]")]
    numbers = (int, float)
    if isinstance(a, numbers) and isinstance(b, numbers) and not isinstance(a, bool) and not isinstance(b, bool):
        if abs(a - b) <= REL_TOL * max(1.0, abs(b)):
            return []
        return [f"{where}: {a!r} in the example, {b!r} composed"]
    return [] if type(a) is type(b) and a == b else [f"{where}: {a!r} in the example, {b!r} composed"]


def annotate(text):
    """The program's flight file with COMMENTS before their keys and HEADER on top; every key of
    COMMENTS must be found (a changed layout is an error, not a file with comments missing)."""
    out, seen = [HEADER], set()
    for line in text.splitlines():
        m = re.match(r"^( *)(\w+):", line)
        key = (len(m.group(1)), m.group(2)) if m else None
        if key in COMMENTS and key not in seen:
            seen.add(key)
            out += [" " * key[0] + "# " + c + "\n" for c in COMMENTS[key].split("\n")]
        out.append(line + "\n")
    missing = sorted(set(COMMENTS) - seen)
    if missing:
        raise SystemExit(f"the composed flight file has no line for {missing}: update COMMENTS")
    return "".join(out)


def write_example(composed, example):
    """examples/flight/: the composed files, annotated; another YAML file left in the folder
    (a loop renamed in the design) is an error to resolve by hand, nothing is deleted here."""
    folder = os.path.dirname(os.path.abspath(example))
    loops = load(composed)["loops"]
    os.makedirs(folder, exist_ok=True)
    with open(composed, encoding="utf-8") as f:
        text = annotate(f.read())
    with open(example, "w", encoding="utf-8") as f:
        f.write(text)
    for loop, name in loops.items():
        with open(os.path.join(os.path.dirname(composed), name), encoding="utf-8") as f:
            body = f.read()
        with open(os.path.join(folder, name), "w", encoding="utf-8") as f:
            f.write(LOOP_HEADER.format(loop=loop) + body)
    print(f"wrote {example} and {len(loops)} loop files")
    written = {os.path.basename(example)} | set(loops.values())
    stray = sorted(f for f in os.listdir(folder) if f.endswith(".yaml") and f not in written)
    if stray:
        raise SystemExit(f"{folder} also holds {stray}, which the flight file no longer names: remove them")


def load(path):
    with open(path, encoding="utf-8") as f:
        return yaml.safe_load(f)


def compose(sdtk, scratch):
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    flight = os.path.join(scratch, "flight.yaml")
    env = dict(os.environ, CYCLONEDDS_URI=private_cyclone_config(os.getpid()))
    # Without --out (which would draw the flight's pictures): the logs go to a new temporary
    # folder, named in the JSON, removed here.
    r = subprocess.run([sdtk, "run", "demo", "--lockstep", "--duration", "0.2", "--save-flight", flight, "--json"],
                       env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=300)
    if r.returncode != 0:
        print(r.stdout.decode(errors="replace") + r.stderr.decode(errors="replace"))
        raise SystemExit(f"sdtk run demo --save-flight exited with {r.returncode}")
    shutil.rmtree(json.loads(r.stdout)["out_dir"], ignore_errors=True)
    return flight


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sdtk", required=True)
    p.add_argument("--example", required=True, help="examples/flight/flight.yaml")
    p.add_argument("--scratch", default=None, help="folder for the composed files (default: a temporary one)")
    p.add_argument("--write", action="store_true", help="(re)write the example from the program's files")
    args = p.parse_args()
    if args.scratch is None:
        args.scratch = tempfile.mkdtemp(prefix="sdtk-flight-example-")
    composed = compose(args.sdtk, args.scratch)
    if args.write:
        write_example(composed, args.example)
    if not os.path.isfile(args.example):
        print(f"{args.example} is missing; make it: {REGENERATE}")
        return 1
    example_doc, composed_doc = load(args.example), load(composed)
    found = differences(example_doc, composed_doc, "flight.yaml")
    loops = composed_doc.get("loops", {}) if isinstance(composed_doc, dict) else {}
    for loop, name in loops.items():
        example_loop = os.path.join(os.path.dirname(args.example), name)
        if not os.path.isfile(example_loop):
            found.append(f"loops.{loop}: {name} is missing beside the example")
            continue
        found += differences(load(example_loop), load(os.path.join(os.path.dirname(composed), name)), name)
    for line in found:
        print(line)
    if found:
        print(f"{len(found)} difference(s): the example is out of date; regenerate it: {REGENERATE}")
        return 1
    print(f"examples/flight: flight.yaml and {len(loops)} loop files equal the composed ones")
    shutil.rmtree(args.scratch, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
