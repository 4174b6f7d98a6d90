#!/usr/bin/env python3
"""A crackrig dataset as one table: a row per run, with its factors, its
truth and, where there is one, crackdiag's diagnosis of it.

Usage: python dataset.py DATASET_DIR [--diagnoses PATH] [--verify] [--json | --csv OUT]

DATASET_DIR is what `crackrig sweep` wrote: the recordings, manifest.csv and
DATASET.md. --diagnoses takes either

* a `results.csv` from `crackdiag score DATASET_DIR -o REPORT_DIR`, or
* a directory of `crackdiag diagnose RUN.mcap --json > RUN.diagnosis.json`
  files (matched to runs by the recording named in their "file" key);

runs without a diagnosis get empty cells. --verify hashes every recording
and compares it with the manifest's sha256 column (exit status 1 on any
mismatch). Plain Python and csv only: load_dataset() returns a list of
dicts, one per run, ready for numpy (np.array([r["truth_depth_pct"] for r in rows])).

Column names are crackrig's: `case_id`; `truth_...` the simulated truth;
`noise_...` the stated probe noise; `factor_...` a sweep factor's level
(`factor_crack_depth_pct` for `crack.depth_pct`); `est_...` an estimate and
`error_...` estimate minus truth. results.csv uses the same names, so rows
join on `case_id` and no name means two things.
"""

import argparse
import csv
import hashlib
import json
import math
import signal
import sys
from pathlib import Path

# Manifest columns that are the run's true crack and its 2X resonance.
TRUTH = ["truth_crack_model", "truth_depth_pct", "truth_location_mm",
         "truth_resonance_2x_hz", "truth_peak_2x_rad"]
TEXT = {"case_id", "file", "sha256", "truth_crack_model"}
# What a diagnosis adds, under these names whichever file it came from.
DIAGNOSIS = ["detected", "est_depth_pct", "est_location_mm", "error_depth_pp", "error_location_mm"]


def value(text):
    """A cell as a number where it is one ("true"/"false" as bool, "" as None)."""
    if text in ("", "true", "false"):
        return None if text == "" else text == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def read_diagnoses(path):
    """{case id: the DIAGNOSIS columns} from results.csv or *.json."""
    path, out = Path(path), {}
    if path.is_file():  # crackdiag score's results.csv: the same column names
        with open(path, newline="") as f:
            for r in csv.DictReader(f):
                out[r["case_id"]] = {k: value(r[k]) for k in DIAGNOSIS}
        return out
    for j in sorted(path.glob("*.json")):  # crackdiag diagnose --json, one per run
        d = json.loads(j.read_text())
        if not isinstance(d, dict) or "file" not in d or "detected" not in d:
            continue  # some other JSON file (a shard's card, say), not a diagnosis
        estimate, error = d.get("estimate") or {}, d.get("error") or {}
        out[Path(d["file"]).stem] = {
            "detected": d.get("detected"), "est_depth_pct": estimate.get("depth_pct"),
            "est_location_mm": estimate.get("location_mm"),
            "error_depth_pp": error.get("depth_pp"), "error_location_mm": error.get("location_mm"),
            # Only the per-run JSON has the measured 2X resonance.
            "measured_resonance_2x_hz": (d.get("measured") or {}).get("resonance_2x_hz"),
            "measured_peak_2x_rad": (d.get("measured") or {}).get("peak_2x_rad")}
    return out


def load_dataset(directory, diagnoses=None, verify=False):
    """The rows of DIRECTORY/manifest.csv, with diagnoses and sha256 checks.

    Returns (rows, factor column names). A factor is a scenario key the sweep
    varied, e.g. "noise.tilt_rad_rms": the manifest's column for it is
    "factor_noise_tilt_rad_rms".
    """
    directory = Path(directory)
    with open(directory / "manifest.csv", newline="") as f:
        reader = csv.DictReader(f)
        factors = [c for c in reader.fieldnames if c.startswith("factor_")]
        # Names and hashes stay text (a hex digest can look like a number).
        rows = [{k: v if k in TEXT else value(v) for k, v in r.items()} for r in reader]
    found = read_diagnoses(diagnoses) if diagnoses else {}
    for r in rows:
        r.update({k: None for k in DIAGNOSIS})
        r.update(found.get(r["case_id"], {}))
        if verify:
            file = directory / r["file"]
            r["sha256_ok"] = sha256(file) == r["sha256"] if file.is_file() else "missing"
    return rows, factors


def cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.5g}"
    return str(v)


def print_table(rows, columns):
    """Aligned columns: text to the left, numbers to the right."""
    text = [[cell(r.get(c)) for c in columns] for r in rows]
    widths = [max([len(c)] + [len(t[i]) for t in text]) for i, c in enumerate(columns)]
    numeric = [all(isinstance(r.get(c), (int, float)) or r.get(c) is None for r in rows)
               for c in columns]
    line = lambda cells: "  ".join(s.rjust(w) if n else s.ljust(w)
                                   for s, w, n in zip(cells, widths, numeric)).rstrip()
    print(line(columns))
    print(line(["-" * w for w in widths]))
    for t in text:
        print(line(t))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dataset", help="directory with manifest.csv (crackrig sweep -o DIR)")
    ap.add_argument("--diagnoses", help="crackdiag score's results.csv, or a directory of diagnose --json files")
    ap.add_argument("--verify", action="store_true", help="check every file's sha256 against the manifest")
    out = ap.add_mutually_exclusive_group()
    out.add_argument("--json", action="store_true", help="print the rows as JSON instead of a table")
    out.add_argument("--csv", metavar="OUT", help="also write the whole table as CSV")
    args = ap.parse_args()
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # `| head` ends the table quietly

    rows, factors = load_dataset(args.dataset, args.diagnoses, args.verify)
    columns = ["case_id"] + factors + TRUTH
    if args.diagnoses:
        columns += [c for c in DIAGNOSIS + ["measured_resonance_2x_hz"] if any(r.get(c) is not None for r in rows)]
    if args.verify:
        columns.append("sha256_ok")
    if args.json:
        print(json.dumps(rows, indent=1))
    else:
        print_table(rows, columns)
        if args.csv:
            with open(args.csv, "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else columns)
                w.writeheader()
                w.writerows(rows)
    bad = [r for r in rows if args.verify and r["sha256_ok"] is not True]
    for r in bad:
        problem = "missing" if r["sha256_ok"] == "missing" else "sha256 differs from manifest.csv"
        print(f"{r['file']}: {problem}", file=sys.stderr)
    if args.verify:
        print(f"{len(rows) - len(bad)} of {len(rows)} recordings match manifest.csv", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
