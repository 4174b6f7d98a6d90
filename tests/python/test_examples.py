#!/usr/bin/env python3
"""Checks examples/python/bode.py and dataset.py against crackdiag.

Makes fresh recordings with the built crackrig (a short dwell-step run, a
short run-up (quiet and noisy) and the 8-run fixtures/noise-sweep.toml dataset), diagnoses
them with crackdiag, runs both example scripts on the same files and
compares the numbers. tests/io/python_examples.rs runs this file under
`cargo test`, passing the binaries in CRACKRIG and CRACKDIAG; by hand, from
the repository root:

    CRACKRIG=target/release/crackrig CRACKDIAG=target/release/crackdiag \\
        python3 tests/python/test_examples.py -v

The scripts need numpy, matplotlib and the mcap readers; without them this
fails (it does not skip) and says what to install.
"""

import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "python"
INSTALL = "pip install -r examples/python/requirements.txt"

try:
    import matplotlib  # noqa: F401
    import mcap  # noqa: F401
    import mcap_protobuf  # noqa: F401
    import numpy  # noqa: F401
except ImportError as e:
    sys.exit(f"test_examples.py: the Python examples need packages that are not installed "
             f"({e}): run `python3 -m {INSTALL}`")

# Tolerances against crackdiag.
#
# Dwell: both find the peak from the same plateau averages, by the same
# half-power quadratic fit of 1/|F|^2, except that bode.py drops a fixed
# 3 s at the start of each plateau and crackdiag drops 6 time constants of
# the rig model's slowest decay (2.6 s at 54 Hz). What is left of the step
# transient at 2.6 s is e^-6 = 0.25 % of a step change (at most a third of
# the amplitude near the peak), so a plateau average moves by less than
# 0.05 % between the two windows; the fit over a 0.3 Hz half-power width
# turns that into well under 1e-3 Hz and 1e-3 of the peak amplitude. That
# is 1/50 of the 0.05 Hz step spacing. Measured: 1.6e-5 Hz and 4e-6.
DWELL_HZ, DWELL_REL = 1e-3, 1e-3
# Ramp: the same revolutions, the same fit, no window to choose: only
# rounding differs (measured 1e-14), so 1e-6 Hz (1/20000 of the 0.017 Hz
# revolution-to-revolution speed spacing) catches any change of method.
RAMP_HZ, RAMP_REL = 1e-6, 1e-6
# The noise floor comes from the same phasors and the same median.
NOISE_REL = 1e-6
# A dwell measures the steady-state peak: against the model's truth the
# measured resonance is within 1/25 of the step spacing (measured 3e-4 Hz).
TRUTH_HZ, TRUTH_REL = 2e-3, 5e-3

WORK = None  # the module's temporary directory, with every fixture in it


def cell(text):
    """A CSV cell as the number it spells, or as text."""
    try:
        return float(text)
    except ValueError:
        return text


def run(*args, check=True):
    p = subprocess.run([str(a) for a in args], cwd=ROOT, capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"{' '.join(map(str, args))} exited {p.returncode}:\n{p.stderr}{p.stdout}")
    return p


def binary(name):
    return os.environ[name.upper()]  # setUpModule has checked it is set


def setUpModule():
    global WORK
    for name in ("CRACKRIG", "CRACKDIAG"):
        if not os.environ.get(name):
            raise RuntimeError(f"set {name} to the built binary, e.g. {name}=target/release/{name.lower()}")
    WORK = Path(tempfile.mkdtemp(prefix="crackrig-examples-"))


def tearDownModule():
    if WORK is not None:
        shutil.rmtree(WORK, ignore_errors=True)


def simulate(name, scenario, *sets):
    out = WORK / f"{name}.mcap"
    if not out.exists():
        set_args = [a for s in sets for a in ("--set", s)]
        run(binary("crackrig"), "simulate", scenario, "-o", out, *set_args)
    return out


def diagnose(path):
    return json.loads(run(binary("crackdiag"), "diagnose", path, "--json").stdout)


def bode_py(path):
    png = path.with_suffix(".png")
    result = json.loads(run(sys.executable, EXAMPLES / "bode.py", path, "-o", png, "--json").stdout)
    return result, png


class BodeScript(unittest.TestCase):
    def check_png(self, png):
        self.assertTrue(png.is_file(), f"{png} not written")
        data = png.read_bytes()
        self.assertEqual(data[:8], b"\x89PNG\r\n\x1a\n", "not a PNG")
        self.assertGreater(len(data), 10_000, "a Bode plot with two axes is more than a blank image")

    def compare(self, py, diag, hz, rel):
        m = diag["measured"]
        self.assertEqual(py["revolutions"], diag["signals"]["revolutions"])
        self.assertEqual(py["bode_source"], m["bode_source"])
        self.assertEqual(py["bode_points"], m["bode_points"])
        self.assertLessEqual(abs(py["resonance_2x_hz"] - m["resonance_2x_hz"]), hz,
                             f"bode.py {py['resonance_2x_hz']} Hz, crackdiag {m['resonance_2x_hz']} Hz")
        self.assertLessEqual(abs(py["peak_2x_rad"] / m["peak_2x_rad"] - 1), rel,
                             f"bode.py {py['peak_2x_rad']} rad, crackdiag {m['peak_2x_rad']} rad")
        self.assertLessEqual(abs(py["noise_rad_rms"] / m["noise_rad_rms"] - 1), NOISE_REL)

    def test_dwell_steps_agree_with_crackdiag_and_the_truth(self):
        # 9 levels 53.8 ... 54.2 Hz across the 53.99 Hz resonance, settle 3 s
        # and record 1 s each, at 5 kHz: 36 s of run.
        run_ = simulate("dwell", "scenarios/gfc-40pct-6mm-dwell.toml",
                        "speed.start_hz=53.8", "speed.end_hz=54.2", "speed.record_s=1",
                        "daq.sample_rate_hz=5000")
        diag = diagnose(run_)
        py, png = bode_py(run_)
        self.assertEqual(py["bode_points"], 9)
        self.compare(py, diag, DWELL_HZ, DWELL_REL)
        truth = diag["truth"]
        self.assertLessEqual(abs(py["resonance_2x_hz"] - truth["resonance_2x_hz"]), TRUTH_HZ)
        self.assertLessEqual(abs(py["peak_2x_rad"] / truth["peak_2x_rad"] - 1), TRUTH_REL)
        self.check_png(png)

    def test_run_up_agrees_with_crackdiag_per_revolution(self):
        # 12 s at 1 Hz/s and 2 kHz, through the 2X resonance of a 40 % crack.
        run_ = simulate("ramp", "fixtures/noise-ramp.toml")
        diag = diagnose(run_)
        py, png = bode_py(run_)
        self.assertGreater(py["revolutions"], 600)
        self.compare(py, diag, RAMP_HZ, RAMP_REL)
        self.check_png(png)

    def test_a_noisy_run_up_agrees_with_crackdiag_after_removing_the_noise_bias(self):
        # At 1e-3 rad RMS per sample the noise adds about 1.4 % to |F|^2 at
        # the peak; both subtract its expected value, so they still agree.
        run_ = simulate("noisy-ramp", "fixtures/noise-ramp.toml", "noise.tilt_rad_rms=1e-3")
        diag = diagnose(run_)
        py, png = bode_py(run_)
        self.assertGreater(py["noise_rad_rms"], 5e-4)
        self.compare(py, diag, RAMP_HZ, RAMP_REL)

    def test_a_file_that_is_not_a_recording_fails_with_a_message(self):
        bad = WORK / "not-a-run.mcap"
        bad.write_bytes(b"hello")
        p = run(sys.executable, EXAMPLES / "bode.py", bad, "-o", WORK / "bad.png", check=False)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("cannot read", p.stderr)
        self.assertNotIn("Traceback", p.stderr)
        self.assertFalse((WORK / "bad.png").exists())


class DatasetScript(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.data = WORK / "sweep"
        run(binary("crackrig"), "sweep", "fixtures/noise-sweep.toml", "-o", cls.data)
        with open(cls.data / "manifest.csv", newline="") as f:
            cls.manifest = list(csv.DictReader(f))

    def table(self, *args, check=True):
        return run(sys.executable, EXAMPLES / "dataset.py", *args, check=check)

    def rows(self, *args):
        return json.loads(self.table(self.data, "--json", *args).stdout)

    def test_one_row_per_manifest_row_with_its_truth_and_score(self):
        report = WORK / "score"
        run(binary("crackdiag"), "score", self.data, "-o", report)
        rows = self.rows("--diagnoses", report / "results.csv", "--verify")
        self.assertEqual(len(rows), len(self.manifest))
        self.assertEqual(len(rows), 8)
        with open(report / "results.csv", newline="") as f:
            scored = {r["case_id"]: r for r in csv.DictReader(f)}
        for row, m in zip(rows, self.manifest):
            self.assertEqual(row["case_id"], m["case_id"])
            self.assertEqual(row["truth_crack_model"], m["truth_crack_model"])
            for key in ("truth_depth_pct", "truth_location_mm", "truth_resonance_2x_hz",
                        "truth_peak_2x_rad", "factor_crack_depth_pct", "factor_noise_tilt_rad_rms"):
                self.assertEqual(row[key], float(m[key]), key)
            self.assertIs(row["sha256_ok"], True)
            s = scored[m["case_id"]]
            self.assertIs(row["detected"], s["detected"] == "true")
            self.assertEqual(row["est_depth_pct"], float(s["est_depth_pct"]))
            self.assertEqual(row["error_location_mm"], float(s["error_location_mm"]))
            # What both tables hold, they hold alike.
            for key in ("file", "truth_depth_pct", "truth_location_mm", "noise_tilt_rad_rms"):
                self.assertEqual(cell(m[key]), cell(s[key]), key)
        # The printed table: a header, a rule, then one line per run in order.
        lines = self.table(self.data, "--diagnoses", report / "results.csv").stdout.splitlines()
        self.assertEqual(len(lines), 2 + len(self.manifest))
        for line, m in zip(lines[2:], self.manifest):
            self.assertTrue(line.startswith(m["case_id"]), line)

    def test_per_run_diagnosis_json_fills_only_its_own_rows(self):
        diagnoses = WORK / "diagnoses"
        diagnoses.mkdir(exist_ok=True)
        chosen = [self.manifest[1], self.manifest[6]]
        expected = {}
        for m in chosen:
            d = diagnose(self.data / m["file"])
            (diagnoses / f"{m['case_id']}.diagnosis.json").write_text(json.dumps(d))
            expected[m["case_id"]] = d
        rows = self.rows("--diagnoses", diagnoses)
        self.assertEqual(len(rows), len(self.manifest))
        for row in rows:
            d = expected.get(row["case_id"])
            if d is None:
                self.assertIsNone(row["detected"], row["case_id"])
                self.assertIsNone(row["est_depth_pct"], row["case_id"])
            else:
                self.assertEqual(row["measured_resonance_2x_hz"], d["measured"]["resonance_2x_hz"])
                self.assertEqual(row["est_location_mm"], d["estimate"]["location_mm"])
                self.assertEqual(row["error_depth_pp"], d["error"]["depth_pp"])

    def test_verify_reports_a_changed_and_a_missing_file(self):
        copy = WORK / "sweep-tampered"
        shutil.copytree(self.data, copy)
        changed, missing = self.manifest[2]["file"], self.manifest[5]["file"]
        with open(copy / changed, "r+b") as f:
            f.seek(1000)
            byte = f.read(1)
            f.seek(1000)
            f.write(bytes([byte[0] ^ 0xFF]))
        (copy / missing).unlink()
        p = self.table(copy, "--verify", check=False)
        self.assertEqual(p.returncode, 1, p.stderr)
        self.assertIn(f"{changed}: sha256 differs", p.stderr)
        self.assertIn(f"{missing}: missing", p.stderr)
        self.assertIn("6 of 8 recordings match", p.stderr)


if __name__ == "__main__":
    unittest.main()
