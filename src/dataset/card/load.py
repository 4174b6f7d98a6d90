import csv
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

root = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
with open(root / "manifest.csv", newline="") as f:
    cases = list(csv.DictReader(f))
for case in cases:
    with open(root / case["file"], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        speed_hz, tilt_2x_rad = [], []
        for _, _, _, rev in reader.iter_decoded_messages(topics=["/rig/revolution"]):
            speed_hz.append(rev.speed_hz)
            tilt_2x_rad.append(rev.tilt_2x_rad)
    peak = max(range(len(tilt_2x_rad)), key=tilt_2x_rad.__getitem__)
    print(
        f"{case['case_id']}: {case['truth_crack_model']} {case['truth_depth_pct']} % at "
        f"{case['truth_location_mm']} mm, true 2X resonance "
        f"{float(case['truth_resonance_2x_hz']):.3f} Hz; "
        f"noise {case['noise_tilt_rad_rms']} rad RMS at "
        f"{meta['crackrig']['daq.sample_rate_hz']} Hz; "
        f"recorded 2X peak {tilt_2x_rad[peak]:.3e} rad at {speed_hz[peak]:.3f} Hz"
    )
