//! Regenerates the paper's Figs. 6, 7, 9, 10 and 11 for both rig presets
//! into `docs/figures/`, and prints the numbers `docs/paper-figures.md`
//! quotes. Run: `cargo run --release --example paper_figures`.

use std::path::Path;

use crackrig::crack::{C45Convention, CrackModel};
use crackrig::maps::{self, Locus};
use crackrig::rig::Rig;
use crackrig::{Rotor, charts};

fn main() -> anyhow::Result<()> {
    let out = Path::new("docs/figures");
    std::fs::create_dir_all(out)?;
    let depths: Vec<f64> = (0..=60).map(f64::from).collect();
    let locs: Vec<f64> = (0..=100).map(f64::from).collect();
    for rig in [Rig::paper(), Rig::paper_inboard()] {
        let p = &rig.preset;
        let undamaged = Rotor::undamaged(&rig)?;
        println!(
            "== rig {p}: undamaged 2X resonance {:.3} Hz, at rest {:.2} Hz",
            undamaged.resonance_2x_hz(),
            undamaged.natural_frequencies_at_rest()[0]
        );

        // Fig. 6: 2X resonance against depth at L1 = 6.35 mm.
        let curves: Vec<(String, Vec<_>)> = [CrackModel::Notch, CrackModel::Gfc]
            .iter()
            .map(|&m| {
                Ok((
                    m.name().to_string(),
                    maps::depth_curve(&rig, m, C45Convention::Full, 6.35e-3, &depths)?,
                ))
            })
            .collect::<anyhow::Result<_>>()?;
        charts::model::depth_curves(&out.join(format!("fig6-{p}.png")), &rig, 6.35, &curves)?;
        for d in [10usize, 20, 30, 40, 50, 60] {
            let (n, g) = (&curves[0].1[d], &curves[1].1[d]);
            println!(
                "fig6 depth {d:2} %: notch {:.3} Hz, gfc {:.3} Hz, difference {:.3} Hz",
                n.resonance_2x_hz,
                g.resonance_2x_hz,
                n.resonance_2x_hz - g.resonance_2x_hz
            );
        }

        // Figs. 7 and 9: maps for both models (and the table convention).
        for (model, conv) in [
            (CrackModel::Notch, C45Convention::Full),
            (CrackModel::Gfc, C45Convention::Full),
            (CrackModel::Gfc, C45Convention::Table),
        ] {
            let m = maps::map(&rig, model, conv, &depths, &locs)?;
            let tag = format!("{}-{}-{p}", model.name(), conv.name());
            charts::model::map_resonance(&out.join(format!("fig7-{tag}.png")), &rig, &m)?;
            charts::model::map_peak(&out.join(format!("fig9-{tag}.png")), &rig, &m)?;
            let lo = m
                .points
                .iter()
                .map(|x| x.resonance_2x_hz)
                .filter(|v| v.is_finite())
                .fold(f64::INFINITY, f64::min);
            println!(
                "fig7 {tag}: 2X resonance spans {lo:.2} to {:.2} Hz",
                undamaged.resonance_2x_hz()
            );
        }

        // Figs. 10 and 11: loci. The paper's 73 and 70 Hz, and contours
        // this rig reaches.
        let top = undamaged.resonance_2x_hz();
        let targets: Vec<f64> = if top > 73.0 {
            vec![73.0, 70.0, 65.0, 60.0]
        } else {
            vec![top - 1.0, top - 2.0, top - 4.0, top - 7.0]
        };
        for conv in [C45Convention::Full, C45Convention::Table] {
            let depths10: Vec<f64> = (10..=60).map(f64::from).collect();
            let loci: Vec<Locus> = targets
                .iter()
                .map(|&t| maps::locus(&rig, CrackModel::Gfc, conv, t, &depths10))
                .collect::<Result<_, _>>()?;
            for l in &loci {
                let first = l.points.first();
                let folds = l
                    .points
                    .windows(3)
                    .filter(|w| {
                        (w[1].peak_2x_rad - w[0].peak_2x_rad).signum()
                            != (w[2].peak_2x_rad - w[1].peak_2x_rad).signum()
                    })
                    .count();
                println!(
                    "fig10 {p} c45 {}: {:.2} Hz contour starts at {} % depth, {} points, magnitude turns {} times, range {:.2e} to {:.2e} rad",
                    conv.name(),
                    l.resonance_2x_hz,
                    first.map_or("-".into(), |x| format!("{:.0}", x.depth_pct)),
                    l.points.len(),
                    folds,
                    l.points
                        .iter()
                        .map(|x| x.peak_2x_rad)
                        .fold(f64::INFINITY, f64::min),
                    l.points.iter().map(|x| x.peak_2x_rad).fold(0.0, f64::max),
                );
            }
            let refs: Vec<&Locus> = loci.iter().collect();
            charts::model::locus(
                &out.join(format!("fig11-gfc-{}-{p}.png", conv.name())),
                &rig,
                &refs,
            )?;
        }
    }
    println!("wrote figures to {}", out.display());
    Ok(())
}
