#!/usr/bin/env python3
"""The 2X Bode plot of a crackrig recording, computed from the raw probe volts.

Usage: python bode.py RUN.mcap -o bode.png [--json] [--settle-s 3.0]

This is what a condition-monitoring system does with the three axial
eddy-current probes and the keyphasor, step by step, in numpy:

1. read the probe calibration from the file's `crackrig` metadata record;
2. volts -> gaps (gap = -V / S) -> the two tilts (gamma_xi, gamma_eta), by
   least squares over the three probes (gap_k = mean gap
   + r (gamma_xi sin a_k - gamma_eta cos a_k));
3. order tracking: between two keyphasor pulses the shaft angle is the
   quadratic in time through them and the pulse before (exact for a
   constant acceleration; a revolution without that pulse is skipped), and
   orders 0 to 4 are fitted to the revolution by least squares; the 2X
   phasor X gives gamma = Re(X e^{2 i theta});
4. the 2X forward whirl, F = (X_xi + i X_eta) / 2, against shaft speed: one
   point per settled plateau of a dwell-step test, one per revolution of a
   run-up or coast-down;
5. the 2X resonance: 1 / |F|^2 of the points above half power is fitted by
   a quadratic in speed, whose vertex is the peak (exact for one resonance).

It follows `crackdiag` (src/analysis/) and gives the same numbers;
tests/python/test_examples.py checks that. Needs: pip install -r requirements.txt
"""

import argparse
import json
import sys

import matplotlib

matplotlib.use("Agg")  # write files only, no display needed
import matplotlib.pyplot as plt
import numpy as np
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

ORDERS = 4  # fit 1X to 4X together, so that 3X and 4X do not leak into 2X
GAMMA2_MEDIAN = 1.678346990016661  # median of a Gamma(2, 1) variable


def read_run(path):
    """The `crackrig` metadata, the sample times and volts (n x 3), the pulses."""
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        meta = next((m.metadata for m in reader.iter_metadata() if m.name == "crackrig"), None)
        if meta is None:
            raise ValueError("no `crackrig` metadata record with the probe calibration")
        blocks, pulses = [], []
        for _, channel, _, msg in reader.iter_decoded_messages(
                topics=["/rig/probes", "/rig/keyphasor"]):
            if channel.topic == "/rig/probes":
                volts = np.column_stack([msg.probe_a, msg.probe_b, msg.probe_c])
                blocks.append((msg.first_sample, volts.astype(np.float64)))
            else:
                pulses.append((msg.revolution, msg.time_s))
    if not blocks or len(pulses) < 2:
        raise ValueError("needs /rig/probes and at least two /rig/keyphasor pulses")
    blocks.sort(key=lambda b: b[0])
    index = np.concatenate([first + np.arange(len(v)) for first, v in blocks])
    t = index / float(meta["daq.sample_rate_hz"])  # sample i is at i / fs
    pulses.sort(key=lambda p: p[1])
    return meta, t, np.concatenate([v for _, v in blocks]), np.array(pulses)


def numbers(text):
    return np.array([float(x) for x in text.split(",")])


def tilts_from_volts(meta, volts):
    """Tilts (n x 2) [rad] and the mask of samples with all probes in range."""
    r = float(meta["probes.radius_mm"]) * 1e-3
    a = np.radians(numbers(meta["probes.angles_deg"]))
    # d gap_k / d(mean gap, gamma_xi, gamma_eta), from src/daq/probes.rs.
    H = np.column_stack([np.ones(3), r * np.sin(a), -r * np.cos(a)])
    gaps = -volts / (float(meta["probes.sensitivity_v_per_mm"]) * 1e3)
    lo, hi = numbers(meta["probes.linear_range_mm"]) * 1e-3
    # A clipped probe says nothing about the tilt. crackdiag then solves from
    # the other two probes; here the sample is dropped, which is simpler.
    ok = np.all((gaps >= lo) & (gaps <= hi), axis=1)
    tilts = (gaps[ok] - float(meta["probes.gap_mm"]) * 1e-3) @ np.linalg.pinv(H)[1:].T
    return tilts, ok, H


def track(t, tilts, t_all, pulses, batch=256):
    """Per revolution: its number, start time, speed [Hz] and 2X phasor (xi, eta)."""
    number, tp = pulses[:, 0].astype(np.int64), pulses[:, 1]
    start = np.searchsorted(t, tp[:-1])  # revolution k: samples with t0 <= t < t1
    end = np.searchsorted(t, tp[1:])
    # The pulse before each revolution's start, for the quadratic angle.
    before = np.concatenate([[np.nan], tp[:-2]])
    follows = np.concatenate([[False], number[1:-1] == number[:-2] + 1])
    # Skip revolutions across a missed pulse or without the pulse before,
    # ones that end after the last sample, and ones too short to fit 9 unknowns.
    keep = (number[1:] == number[:-1] + 1) & follows & (tp[1:] <= t_all[-1]) & (end - start >= 2 * ORDERS + 1)
    number, t0, t1, start, end = number[:-1][keep], tp[:-1][keep], tp[1:][keep], start[keep], end[keep]
    tprev = t0 - before[keep]
    # theta = a u + b u^2 through (-tprev, -2 pi), (0, 0) and (t1 - t0, 2 pi).
    T = t1 - t0
    qb = 2 * np.pi * (tprev - T) / (tprev * T * (tprev + T))
    qa = (2 * np.pi - qb * T * T) / T
    x2 = np.empty((len(t0), 2), complex)
    k = np.arange(1, ORDERS + 1)
    for b in range(0, len(t0), batch):  # a batch of revolutions at a time bounds the memory
        s, e = start[b:b + batch], end[b:b + batch]
        idx = s[:, None] + np.arange((e - s).max())  # one row per revolution, padded
        inside = idx < e[:, None]
        idx = np.minimum(idx, len(t) - 1)
        u = t[idx] - t0[b:b + batch, None]
        theta = u * (qa[b:b + batch, None] + qb[b:b + batch, None] * u)
        kt = theta[..., None] * k
        basis = np.concatenate([np.ones_like(theta)[..., None], np.cos(kt), np.sin(kt)], axis=-1)
        basis *= inside[..., None]  # padding adds nothing to the sums
        # Least squares, not a plain DFT: a revolution does not hold a whole
        # number of samples, so the sampled basis is not quite orthogonal.
        bt = basis.transpose(0, 2, 1)
        coef = np.linalg.solve(bt @ basis, bt @ tilts[idx])  # normal equations, per revolution
        # a cos 2 theta + b sin 2 theta = Re((a - i b) e^{2 i theta})
        x2[b:b + batch] = coef[:, 2] - 1j * coef[:, ORDERS + 2]
    return number, t0, 1.0 / (t1 - t0), x2


def noise_floor(meta, H, number, speed, x2):
    """Tilt noise per sample [rad RMS]: from the revolution-to-revolution
    scatter of the 2X phasor (a second difference cancels a signal that
    changes linearly), but at least the ADC's quantisation."""
    fs = float(meta["daq.sample_rate_hz"])
    ok = number[2:] == number[:-2] + 2
    d = x2[2:] - 2 * x2[1:-1] + x2[:-2]
    q = np.sort((np.abs(d) ** 2).sum(axis=1)[ok] * fs / speed[1:-1][ok])
    scatter = np.sqrt(q[len(q) // 2] / (24 * GAMMA2_MEDIAN)) if len(q) else 0.0
    bits, (lo, hi) = int(meta["adc.bits"]), numbers(meta["adc.range_v"])
    if bits == 0:
        return scatter
    gap_rms = (hi - lo) / 2 ** bits / (float(meta["probes.sensitivity_v_per_mm"]) * 1e3) / 12 ** 0.5
    tilt_per_gap = np.sqrt(np.diag(np.linalg.inv(H.T @ H))[1:].mean())
    return max(scatter, gap_rms * tilt_per_gap)


def plateaus(number, speed):
    """Runs of >= 10 consecutive revolutions at one speed (within 1e-6)."""
    runs, first = [], 0
    for k in range(1, len(speed) + 1):
        if (k == len(speed) or number[k] != number[k - 1] + 1
                or abs(speed[k] - speed[first]) > 1e-6 * max(speed[k], speed[first])):
            if k - first >= 10:
                runs.append((first, k))
            first = k
    return runs


def bode_points(number, t0, speed, x2, settle_s):
    """(speed, mean 2X phasor, revolutions) per settled plateau or per revolution."""
    runs = plateaus(number, speed)
    on_plateau = sum(e - s for s, e in runs)
    # Steady-state points if >= 3 plateaus hold half the revolutions (a
    # dwell-step test) or one holds 90 % (a constant speed), as crackdiag decides.
    if len(runs) >= 3 and 2 * on_plateau >= len(speed) or len(runs) == 1 and 10 * on_plateau >= 9 * len(speed):
        points = []
        for s, e in runs:
            # The response to each speed step decays with the rig's slowest
            # free decay: 3 s is 6 of its time constants near 54 Hz (crackdiag
            # computes it from the rig model); never more than 3/4 of a plateau.
            plateau_s = t0[e - 1] + 1 / speed[e - 1] - t0[s]
            s += np.searchsorted(t0[s:e], t0[s] + min(settle_s, 0.75 * plateau_s))
            if s < e:
                points.append((speed[s:e].mean(), x2[s:e].mean(axis=0), e - s))
        return "plateaus", points
    return "revolutions", [(f, x, 1) for f, x in zip(speed, x2)]


def find_peak(f, a2):
    """Speed and amplitude of the 2X peak from the points' forward |F|^2."""
    half = 2 if len(f) >= 25 else 0  # a ramp's single revolutions are noisy: smooth over 5
    window = np.ones(2 * half + 1)
    smooth = np.convolve(a2, window, "same") / np.convolve(np.ones(len(a2)), window, "same")
    top = smooth.argmax()
    lo, hi = top, top + 1
    while lo > 0 and smooth[lo - 1] >= 0.5 * smooth[top]:
        lo -= 1
    while hi < len(f) and smooth[hi] >= 0.5 * smooth[top]:
        hi += 1
    if hi - lo < 3:  # a peak narrower than the spacing: its three nearest points
        hi = min(max(top - 1, 0) + 3, len(f))
        lo = max(hi - 3, 0)
    u, a = f[lo:hi] - f[top], a2[lo:hi]
    if hi - lo < 3 or (a > 0).sum() < 3:
        return f[top], np.sqrt(smooth[top])
    # Near a single resonance 1/|F|^2 is a parabola in speed.
    c2, c1, c0 = np.polyfit(u[a > 0], 1 / a[a > 0], 2)
    v = np.clip(-c1 / (2 * c2), u.min(), u.max()) if c2 > 0 else None
    if v is None or c0 + c1 * v + c2 * v * v <= 0:
        return f[top], np.sqrt(smooth[top])
    return f[top] + v, (c0 + c1 * v + c2 * v * v) ** -0.5


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run", help="a crackrig recording (.mcap)")
    ap.add_argument("-o", "--output", default="bode.png", help="plot file (PNG, SVG, PDF)")
    ap.add_argument("--json", action="store_true", help="print the results as JSON")
    ap.add_argument("--settle-s", type=float, default=3.0, help="seconds dropped at the start of each plateau")
    args = ap.parse_args()

    try:
        meta, t_all, volts, pulses = read_run(args.run)
    except Exception as e:  # a damaged file raises many kinds (McapError, struct.error, ...)
        sys.exit(f"bode.py: cannot read {args.run}: {e}")
    tilts, ok, H = tilts_from_volts(meta, volts)
    number, t0, speed, x2 = track(t_all[ok], tilts, t_all, pulses)
    sigma = noise_floor(meta, H, number, speed, x2)
    kind, points = bode_points(number, t0, speed, x2, args.settle_s)
    if not points:
        sys.exit(f"bode.py: {args.run}: no complete revolution to order-track")
    f = np.array([p[0] for p in points])
    fwd = np.array([0.5 * (p[1][0] + 1j * p[1][1]) for p in points])  # forward whirl part
    # Remove the noise's mean square from |F|^2: E|n_F|^2 = 2 sigma^2 / (samples averaged).
    n_avg = np.array([p[2] for p in points]) * float(meta["daq.sample_rate_hz"]) / f
    a2 = np.maximum(np.abs(fwd) ** 2 - 2 * sigma ** 2 / n_avg, 0)
    f_peak, a_peak = find_peak(f, a2)

    fig, (ax_a, ax_p) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    style = dict(marker="o", ms=4) if kind == "plateaus" else dict(lw=0.8)
    ax_a.plot(f, np.abs(fwd) * 1e3, **style)
    ax_a.axvline(f_peak, ls="--", c="gray", label=f"2X peak {a_peak * 1e3:.3f} mrad at {f_peak:.3f} Hz")
    ax_a.set_ylabel("2X forward tilt [mrad]")
    ax_a.legend(loc="upper right")
    ax_a.set_title(f"{meta.get('scenario.name', args.run)}: 2X Bode ({kind}, {len(f)} points)")
    # Phase lag of the forward 2X whirl behind twice the keyphasor angle.
    ax_p.plot(f, np.degrees(np.unwrap(-np.angle(fwd))), **style)
    ax_p.set_ylabel("2X phase lag [deg]")
    ax_p.set_xlabel("shaft speed [Hz]")
    for ax in (ax_a, ax_p):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.output, dpi=120)

    result = {"file": args.run, "bode_source": kind, "resonance_2x_hz": float(f_peak),
              "peak_2x_rad": float(a_peak), "revolutions": int(len(number)),
              "bode_points": len(points), "noise_rad_rms": float(sigma),
              "samples": int(len(t_all)), "excluded_samples": int((~ok).sum()), "plot": args.output}
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"{args.run}: {kind}, {len(number)} revolutions, {len(points)} Bode points; "
              f"2X peak {a_peak:.4e} rad at {f_peak:.4f} Hz; noise {sigma:.2e} rad RMS; wrote {args.output}")


if __name__ == "__main__":
    main()
