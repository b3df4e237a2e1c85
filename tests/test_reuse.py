#!/usr/bin/python3
"""cases/dense.py --reuse (and impact_size.py's): which finished runs a sweep keeps.

A run is kept only when its provenance says it completed and its first session ran the same
binary with the same options; before 25 December any summary.json was kept, so a sweep run again
with other options silently reported the old runs. Each case below is a provenance file written
as the case binaries write it (src/run_control.hpp), judged against the command the sweep asks
for. Exit status 1 and one line per wrong verdict."""
import json
import os
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "cases"))
import dense  # noqa: E402

failures = []


def check(what, got, want):
    if got != want:
        failures.append(f"{what}: got {got}, expected {want}")


with tempfile.TemporaryDirectory() as tmp:
    os.chdir(tmp)
    bed = os.path.join("beds", "bed.data")
    os.makedirs("beds")
    open(bed, "w").close()
    binary = "/some/build/bin/impact-walton"
    asked = ["--bed", bed, "--drop-height", "0.05", "--t-c", "2.5e-05", "--quiet", "--out", "run", "--overwrite"]

    def provenance(command, status="complete", sessions=1, out="run"):
        os.makedirs(out, exist_ok=True)
        with open(os.path.join(out, "provenance.json"), "w") as f:
            json.dump({"status": status, "sessions": [{"command_line": command}] * sessions}, f)
        return out

    same = dense.same_run
    check("the very command", same(binary, asked, provenance([binary] + asked)), True)
    check("another build folder, numbers spelt otherwise, by hand elsewhere",
          same(binary, asked, provenance(["/other/impact-walton", "--bed", os.path.abspath(bed), "--drop-height",
                                          "5e-2", "--t-c", "2.5e-5", "--out", "/elsewhere", "--threads", "2"])), True)
    check("resumed once (two sessions)", same(binary, asked, provenance([binary] + asked, sessions=2)), True)
    check("another drop height", same(binary, asked, provenance([binary] + [
        "--bed", bed, "--drop-height", "0.2", "--t-c", "2.5e-05", "--quiet", "--out", "run", "--overwrite"])), False)
    check("an option more", same(binary, asked, provenance([binary] + asked + ["--aim-x", "0.004"])), False)
    check("an option less", same(binary, asked, provenance([binary] + asked[2:])), False)
    check("another model", same(binary, asked, provenance(["/some/build/bin/impact-pournin"] + asked)), False)
    check("another bed file", same(binary, asked, provenance([binary, "--bed", "other.data"] + asked[2:])), False)
    for status in ("running", "failed", "limit", "interrupted"):
        check(f"a run whose status is {status}", same(binary, asked, provenance([binary] + asked, status=status)), False)
    check("no provenance", same(binary, asked, "nowhere"), False)
    os.makedirs("broken")
    with open(os.path.join("broken", "provenance.json"), "w") as f:
        f.write("{not json")
    check("a provenance that does not parse", same(binary, asked, "broken"), False)

    # run() itself: a stand-in binary that writes a fresh summary into its --out.
    fake = os.path.abspath("impact-fake")
    with open(fake, "w") as f:
        f.write('#!/bin/sh\nwhile [ "$1" != "--out" ]; do shift; done\necho \'{"made": "now"}\' > "$2/summary.json"\n')
    os.chmod(fake, 0o755)
    dense.REUSE = True
    args = ["--drop-height", "0.05"]
    command = args + ["--quiet", "--out", "kept", "--overwrite"]
    for label, prov_command, want in (("the same run", [fake] + command, "before"),
                                      ("a run of other options", [fake, "--drop-height", "0.2"] + command[2:], "now")):
        provenance(prov_command, out="kept")
        with open(os.path.join("kept", "summary.json"), "w") as f:
            json.dump({"made": "before"}, f)
        summary, err = dense.run(fake, args, "kept")
        check(f"run() --reuse on {label}", (summary or {}).get("made", err), want)

for line in failures:
    print(line)
print(f"{len(failures)} wrong verdicts")
sys.exit(1 if failures else 0)
