//! The model-mismatch study of docs/model-mismatch.md: every case of a sweep
//! over as-built rigs is run up and diagnosed four ways, on the nominal rig
//! and on the rig calibrated from a healthy tap test and slow roll of the
//! same machine, each with and without slow-roll runout compensation.
//! Writes `results.csv` (one row per case and way) and `summary.md` into
//! the output directory and prints the summary. Run:
//! `cargo run --release --example model_mismatch -- scenarios/model-mismatch.toml -o model-mismatch`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Parser;
use crackrig::calibrate::rig_file::CalibratedRig;
use crackrig::calibrate::session::{Outcome, calibrate};
use crackrig::diagnose::fit::CHI2_2DOF_95;
use crackrig::diagnose::{self, Diagnosis};
use crackrig::scenario::{Case, Scenario, Sweep};
use crackrig::simulate::{self, simulate};
use rayon::prelude::*;

#[derive(Parser)]
struct Args {
    /// The sweep file (scenarios/model-mismatch.toml).
    sweep: PathBuf,
    /// Where results.csv and summary.md go.
    #[arg(short, long, default_value = "model-mismatch")]
    output: PathBuf,
}

/// The healthy runs the calibration is made from, as overrides of the
/// case without its crack: the machine at rest, struck with a hand hammer
/// (0.3 N s, firm enough for the ring-down to stand out of 1e-3 rad of
/// probe noise), and turning slowly.
const HEALTHY_RUNS: [(&str, &[(&str, &str)]); 2] = [
    (
        "tap",
        &[
            ("speed", "{ profile = \"tap\" }"),
            ("tap", "{ impulse_n_s = 0.3 }"),
        ],
    ),
    (
        "slowroll",
        &[(
            "speed",
            "{ profile = \"constant\", start_hz = 3.0, duration_s = 20.0 }",
        )],
    ),
];

/// The four ways a run-up is diagnosed.
const WAYS: [&str; 4] = [
    "nominal",
    "nominal+runout",
    "calibrated",
    "calibrated+runout",
];

/// A case's overrides without the crack and the name: the cases that share
/// them are the same machine at the same noise level, calibrated once.
fn machine_key(case: &Case) -> Vec<(String, String)> {
    case.overrides
        .iter()
        .filter(|(k, _)| k != "name" && !k.starts_with("crack."))
        .cloned()
        .collect()
}

/// Calibrates on the healthy tap test and slow roll of `key`'s machine
/// (calibration `n` of the study, which names its files).
fn calibrate_machine(
    sweep: &Sweep,
    key: &[(String, String)],
    n: usize,
    dir: &Path,
) -> anyhow::Result<Outcome> {
    let mut files = Vec::new();
    for (run, extra) in HEALTHY_RUNS {
        let mut overrides = key.to_vec();
        overrides.push(("crack.model".into(), "none".into()));
        overrides.extend(extra.iter().map(|(k, v)| (k.to_string(), v.to_string())));
        let s = Scenario::from_toml(
            &sweep.base_text,
            &sweep.base_path.display().to_string(),
            &overrides,
        )?;
        let path = dir.join(format!("{run}-{n}.mcap"));
        simulate(&s, &path, &simulate::Options::default())?;
        files.push(path);
    }
    let outcome = calibrate(&files.iter().map(PathBuf::as_path).collect::<Vec<_>>())?;
    for f in &files {
        std::fs::remove_file(f)?;
    }
    Ok(outcome)
}

/// `message` with the temporary directory left out of its paths, so that
/// the results do not depend on where it was.
fn relative(message: &str, dir: &Path) -> String {
    message.replace(&format!("{}/", dir.display()), "")
}

/// One case diagnosed one way.
struct Row {
    /// Index into the sweep's cases.
    case: usize,
    way: &'static str,
    /// The crack: depth [%], location [mm].
    truth: (f64, f64),
    /// The diagnosis with the modulus [GPa] and beta of the rig it
    /// modelled, or why there is none.
    result: Result<(Diagnosis, f64, f64), String>,
    /// The machine's modulus [GPa] and beta.
    as_built: (f64, f64),
}

impl Row {
    /// Estimate minus truth (depth pp, location mm).
    fn error(&self) -> Option<(f64, f64)> {
        let e = self.result.as_ref().ok()?.0.estimate?;
        Some((e.depth_pct - self.truth.0, e.location_mm - self.truth.1))
    }

    /// Squared Mahalanobis distance of the truth from the estimate, with the
    /// fit's standard deviations and correlation.
    fn mahalanobis2(&self) -> Option<f64> {
        let (ed, el) = self.error()?;
        let f = self.result.as_ref().ok()?.0.fit.as_ref()?;
        let (x, y, r) = (ed / f.depth_std_pp, el / f.location_std_mm, f.correlation);
        Some((x * x - 2.0 * r * x * y + y * y) / (1.0 - r * r))
    }
}

/// The four rigs of one machine: nominal, nominal with the slow roll's
/// runout, calibrated without it, calibrated with it.
fn rigs(cal: &Outcome) -> anyhow::Result<[Option<CalibratedRig>; 4]> {
    // The recordings' own nominal rig, so that nothing but the runout differs.
    let mut nominal_runout = CalibratedRig::new(&cal.nominal.to_rig()?)?;
    nominal_runout.runout = cal.rig.runout.clone();
    let mut no_runout = cal.rig.clone();
    no_runout.runout = None;
    Ok([
        None,
        Some(nominal_runout),
        Some(no_runout),
        Some(cal.rig.clone()),
    ])
}

fn run_case(
    sweep: &Sweep,
    case: &Case,
    cal: &Result<Outcome, String>,
    dir: &Path,
) -> anyhow::Result<Vec<Row>> {
    let s = sweep.scenario(case)?;
    let truth = (s.crack.depth_ratio * 100.0, s.crack.location * 1e3);
    let as_built = (
        s.as_built.rig.youngs_modulus / 1e9,
        s.as_built.rig.damping_beta,
    );
    let path = dir.join(format!("{}.mcap", case.id));
    simulate(&s, &path, &simulate::Options::default())?;
    let rigs = match cal {
        Ok(c) => rigs(c)?.map(Ok),
        Err(e) => [Ok(None), Err(e.clone()), Err(e.clone()), Err(e.clone())],
    };
    let rows = WAYS
        .iter()
        .zip(rigs)
        .map(|(&way, rig)| {
            let result = rig.and_then(|rig| {
                let used = rig.as_ref().map(|r| (r, way));
                let model = rig.as_ref().map_or(&s.rig, |r| &r.rig);
                let (e, b) = (model.youngs_modulus / 1e9, model.damping_beta);
                diagnose::diagnose_with(&path, &diagnose::Options::default(), used)
                    .map(|(d, _)| (d, e, b))
                    .map_err(|e| relative(&e.to_string(), dir))
            });
            Row {
                case: case.index,
                way,
                truth,
                result,
                as_built,
            }
        })
        .collect();
    std::fs::remove_file(&path)?;
    Ok(rows)
}

/// The factors with more than one level: the crack's (`crack`) or the others.
fn varied(sweep: &Sweep, crack: bool) -> Vec<&str> {
    sweep
        .factors
        .iter()
        .filter(|(k, levels)| levels.len() > 1 && k.starts_with("crack.") == crack)
        .map(|(k, _)| k.as_str())
        .collect()
}

/// The case's levels of `keys`, or `all` if there are none.
fn levels(case: &Case, keys: &[&str]) -> String {
    if keys.is_empty() {
        return "all".into();
    }
    let v: Vec<&str> = case
        .factors
        .iter()
        .filter(|(k, _)| keys.contains(&k.as_str()))
        .map(|(_, v)| v.as_str())
        .collect();
    v.join(", ")
}

/// The `q` quantile by linear interpolation between order statistics.
fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let h = q * (v.len() - 1) as f64;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    v[lo] + (h - lo as f64) * (v[hi] - v[lo])
}

/// A Markdown table of `rows` grouped by `group` (in first-seen order) and way.
fn summary(rows: &[Row], group_name: &str, group: impl Fn(&Row) -> String, tol_mm: f64) -> String {
    let mut groups: Vec<(String, &str)> = Vec::new();
    for r in rows {
        let g = (group(r), r.way);
        if !groups.contains(&g) {
            groups.push(g);
        }
    }
    let mut out = format!(
        "| {group_name} | rig | runs | median abs depth error [pp] | 90th pct [pp] | \
         median abs location error [mm] | within 2 pp and {tol_mm:.2} mm | 95 % region covers truth | \
         median reduced chi2 | with warnings | failed |\n|---|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for (g, way) in groups {
        let sel: Vec<&Row> = rows
            .iter()
            .filter(|r| group(r) == g && r.way == way)
            .collect();
        let errs: Vec<(f64, f64)> = sel.iter().filter_map(|r| r.error()).collect();
        let mut depth: Vec<f64> = errs.iter().map(|e| e.0.abs()).collect();
        let mut loc: Vec<f64> = errs.iter().map(|e| e.1.abs()).collect();
        let ok: Vec<&(Diagnosis, f64, f64)> =
            sel.iter().filter_map(|r| r.result.as_ref().ok()).collect();
        let mut chi2: Vec<f64> = ok
            .iter()
            .filter_map(|d| Some(d.0.fit.as_ref()?.chi2_reduced))
            .collect();
        let n = sel.len() as f64;
        let share = |k: usize| format!("{:.0} %", 100.0 * k as f64 / n);
        let within = errs
            .iter()
            .filter(|e| e.0.abs() <= 2.0 && e.1.abs() <= tol_mm)
            .count();
        let covered = sel
            .iter()
            .filter(|r| r.mahalanobis2().is_some_and(|m| m <= CHI2_2DOF_95))
            .count();
        out += &format!(
            "| {g} | {way} | {} | {:.2} | {:.2} | {:.2} | {} | {} | {:.2} | {} | {} |\n",
            sel.len(),
            quantile(&mut depth, 0.5),
            quantile(&mut depth, 0.9),
            quantile(&mut loc, 0.5),
            share(within),
            share(covered),
            quantile(&mut chi2, 0.5),
            share(ok.iter().filter(|d| !d.0.warnings.is_empty()).count()),
            sel.len() - errs.len(),
        );
    }
    out
}

fn write_csv(path: &Path, sweep: &Sweep, cases: &[Case], rows: &[Row]) -> anyhow::Result<()> {
    let mut w = csv::Writer::from_path(path)?;
    let mut header: Vec<String> = ["case_id", "replicate", "seed"].map(String::from).to_vec();
    header.extend(sweep.factors.iter().map(|(k, _)| k.clone()));
    header.extend(
        [
            "way",
            "truth_depth_pct",
            "truth_location_mm",
            "est_depth_pct",
            "est_location_mm",
            "error_depth_pp",
            "error_location_mm",
            "std_depth_pp",
            "std_location_mm",
            "calibration_std_depth_pp",
            "calibration_std_location_mm",
            "correlation",
            "mahalanobis2",
            "region_covers_truth",
            "chi2_reduced",
            "warnings",
            "as_built_youngs_modulus_gpa",
            "model_youngs_modulus_gpa",
            "as_built_damping_beta",
            "model_damping_beta",
            "failure",
        ]
        .map(String::from),
    );
    w.write_record(&header)?;
    let num = |x: Option<f64>| x.map_or(String::new(), |x| format!("{x}"));
    for r in rows {
        let case = &cases[r.case];
        let mut rec = vec![
            case.id.clone(),
            case.replicate.to_string(),
            case.seed.to_string(),
        ];
        rec.extend(case.factors.iter().map(|(_, v)| v.clone()));
        let ok = r.result.as_ref().ok();
        let fit = ok.and_then(|d| d.0.fit.as_ref());
        let est = ok.and_then(|d| d.0.estimate);
        let err = r.error();
        rec.push(r.way.to_string());
        rec.extend([r.truth.0, r.truth.1].map(|x| format!("{x}")));
        rec.extend([
            num(est.map(|e| e.depth_pct)),
            num(est.map(|e| e.location_mm)),
            num(err.map(|e| e.0)),
            num(err.map(|e| e.1)),
            num(fit.map(|f| f.depth_std_pp)),
            num(fit.map(|f| f.location_std_mm)),
            num(fit.map(|f| f.calibration_depth_std_pp)),
            num(fit.map(|f| f.calibration_location_std_mm)),
            num(fit.map(|f| f.correlation)),
            num(r.mahalanobis2()),
            r.mahalanobis2()
                .map_or(String::new(), |m| (m <= CHI2_2DOF_95).to_string()),
            num(fit.map(|f| f.chi2_reduced)),
            ok.map_or(String::new(), |d| d.0.warnings.len().to_string()),
            format!("{}", r.as_built.0),
            num(ok.map(|d| d.1)),
            format!("{}", r.as_built.1),
            num(ok.map(|d| d.2)),
            match &r.result {
                Err(e) => e.clone(),
                Ok((d, ..)) if d.estimate.is_none() => "no estimate (no crack detected)".into(),
                Ok(_) => String::new(),
            },
        ]);
        w.write_record(&rec)?;
    }
    w.flush()?;
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let sweep = Sweep::from_file(&args.sweep)?;
    sweep.validate_all()?;
    let cases = sweep.cases();
    let tmp = tempfile::tempdir()?;
    let started = std::time::Instant::now();

    let keys: Vec<Vec<(String, String)>> = {
        let mut k: Vec<_> = cases.iter().map(machine_key).collect();
        k.sort();
        k.dedup();
        k
    };
    let cals: BTreeMap<Vec<(String, String)>, Result<Outcome, String>> = keys
        .par_iter()
        .enumerate()
        .map(|(n, k)| {
            let cal = calibrate_machine(&sweep, k, n, tmp.path());
            let cal = cal.map_err(|e| relative(&format!("calibration: {e:#}"), tmp.path()));
            (k.clone(), cal)
        })
        .collect();
    let rows: Vec<Row> = cases
        .par_iter()
        .map(|c| {
            run_case(&sweep, c, &cals[&machine_key(c)], tmp.path()).with_context(|| c.id.clone())
        })
        .collect::<anyhow::Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .collect();

    std::fs::create_dir_all(&args.output)?;
    write_csv(&args.output.join("results.csv"), &sweep, &cases, &rows)?;
    let shaft_mm = sweep.scenario(&cases[0])?.rig.shaft_length * 1e3;
    let tol_mm = 0.05 * shaft_mm;
    let table = |crack: bool| {
        let keys = varied(&sweep, crack);
        let name = if keys.is_empty() {
            "cases".into()
        } else {
            keys.join(", ")
        };
        let body = summary(&rows, &name, |r| levels(&cases[r.case], &keys), tol_mm);
        format!("By {name}:\n\n{body}")
    };
    let md = format!(
        "{} cases ({} machines) x {} ways; medians and the 90th percentile over the runs \
         with an estimate.\n\n{}\n{}",
        cases.len(),
        sweep.replicates,
        WAYS.len(),
        table(false),
        table(true),
    );
    std::fs::write(args.output.join("summary.md"), &md)?;
    print!("{md}");
    eprintln!(
        "wrote {} and summary.md in {:.0} s",
        args.output.join("results.csv").display(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
