//! `crackdiag`: the crack analyzer. Diagnoses crack depth and location from
//! the probe voltages and keyphasor of a recording (never its truth), and
//! scores diagnoses against the truth over a dataset. Parses arguments, then
//! calls the library.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use clap::{Args, CommandFactory, Parser, Subcommand, ValueEnum};
use rayon::prelude::*;

use crackrig::Error;
use crackrig::calibrate::rig_file::CalibratedRig;
use crackrig::charts::{self, Format};
use crackrig::cli::exit::{self, Status};
use crackrig::cli::shell::{self, CompletionsArgs, ManArgs};
use crackrig::cli::stdout::Printer;
use crackrig::crack::{C45Convention, CrackModel};
use crackrig::diagnose::score::{self, FileScore, Tolerance};
use crackrig::diagnose::{self, Method, Options};
use crackrig::output::{check_outputs, create_output_dir};
use crackrig::record::Recording;

#[derive(Parser)]
#[command(
    name = "crackdiag",
    version,
    about = "Diagnose crack depth and location from crackrig MCAP recordings, and score diagnoses against the truth"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Diagnose one recording: detection, the measured 2X resonance, candidates and the estimate
    Diagnose(DiagnoseArgs),
    /// Diagnose every recording (or score someone else's estimates) and tabulate accuracy by noise level
    Score(ScoreArgs),
    /// Vibration plots of one recording: Bode, polar, orbit, cascade and full spectrum
    Report(ReportArgs),
    /// Calibrate the rig on recordings of the healthy machine (a tap test, a slow roll, a run-up)
    Calibrate(CalibrateArgs),
    /// Print the completion script of crackdiag for a shell (bash, zsh, fish, elvish, powershell)
    Completions(CompletionsArgs),
    /// Write the man pages of crackdiag, one for the tool and one per subcommand (roff)
    Man(ManArgs),
}

#[derive(Args)]
struct CalibrateArgs {
    /// Recordings of the healthy machine: a tap test at rest (stiffness, damping, support), a slow
    /// roll at a constant speed of at most 4 Hz (runout), run-ups (health check)
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// The calibrated rig file to write (for `crackdiag diagnose --rig`)
    #[arg(short = 'o', long, value_name = "RIG.toml")]
    output: PathBuf,
    /// Print the calibration as JSON
    #[arg(long)]
    json: bool,
    /// Replace the output file if it exists
    #[arg(long)]
    force: bool,
}

/// `--assume`'s values: the crack models the analyzer can fit (a model of
/// no crack has no depth or location to estimate).
fn assumed_model() -> impl TypedValueParser<Value = CrackModel> {
    PossibleValuesParser::new([
        PossibleValue::new("gfc").help("Gaping fatigue crack (Eqs. 15-22)"),
        PossibleValue::new("notch").help("Machined notch (Eqs. 11-14)"),
    ])
    .map(|s| CrackModel::from_str(&s, false).expect("each possible value names a crack model"))
}

#[derive(Args, Clone)]
struct DiagnoseOpts {
    /// Diagnostic procedure
    #[arg(long, value_enum, default_value = "fit")]
    method: Method,
    /// Crack model the analyzer assumes (it may differ from the one that made the data)
    #[arg(long, value_parser = assumed_model(), default_value = "gfc")]
    assume: CrackModel,
    /// c45 convention of the assumed GFC's local compliance
    #[arg(long, value_enum, default_value = "full")]
    c45: C45Convention,
    /// Chance that an uncracked run is reported cracked, in (0, 0.5]
    #[arg(long, default_value_t = 1e-3, value_name = "P")]
    false_alarm_rate: f64,
    /// Analyse the intact prefix of a recording that was cut short (the result says so)
    #[arg(long)]
    allow_incomplete: bool,
}

#[derive(Args)]
struct DiagnoseArgs {
    /// Recording (.mcap) from crackrig simulate or a rig with the same layout
    file: PathBuf,
    #[command(flatten)]
    opts: DiagnoseOpts,
    /// Model the machine with this calibrated rig (from `crackdiag calibrate`) instead of the
    /// recording's nominal one: compensates its slow-roll runout and adds its uncertainty to the
    /// estimate's
    #[arg(long, value_name = "RIG.toml")]
    rig: Option<PathBuf>,
    /// Print the diagnosis as JSON
    #[arg(long)]
    json: bool,
    /// Write plots (2X Bode with the model for the estimate, contour map with candidates, and the
    /// plots of `report`) into DIR, created if missing; files there are replaced only with --force
    #[arg(long, value_name = "DIR", alias = "plot")]
    plot_dir: Option<PathBuf>,
    /// Plot format
    #[arg(long, value_enum, default_value = "png")]
    format: Format,
    /// Replace output files that exist (without it, a command that would replace one writes nothing)
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct ScoreArgs {
    /// Dataset directories (their *.mcap) and/or recordings
    #[arg(required = true)]
    inputs: Vec<PathBuf>,
    /// Directory for results.csv, summary.csv, by-crack.csv, confusion.json, report.md and accuracy plots, created
    /// if missing; files there are replaced only with --force
    #[arg(short = 'o', long, value_name = "DIR")]
    output: Option<PathBuf>,
    /// Worker threads [default: all cores]
    #[arg(long)]
    jobs: Option<usize>,
    /// Score these estimates (JSON lines: file or case_id, est_depth_pct, est_location_mm[, detected][, fault]) instead of diagnosing
    #[arg(long, value_name = "FILE.jsonl")]
    estimates: Option<PathBuf>,
    /// Depth tolerance [pp of diameter]
    #[arg(long, default_value_t = 2.0)]
    tol_depth_pp: f64,
    /// Location tolerance [% of the shaft length]
    #[arg(long, default_value_t = 5.0)]
    tol_location_pct: f64,
    #[command(flatten)]
    opts: DiagnoseOpts,
    /// Replace output files that exist (without it, a command that would replace one writes nothing)
    #[arg(long)]
    force: bool,
}

#[derive(Args)]
struct ReportArgs {
    /// Recording (.mcap)
    file: PathBuf,
    /// Directory for the plots, created if missing; files there are replaced only with --force
    #[arg(long, value_name = "DIR", alias = "output", short_alias = 'o')]
    plot_dir: PathBuf,
    /// Speed for the orbit plot [Hz; default: the 2X peak]
    #[arg(long, value_name = "HZ")]
    orbit_speed_hz: Option<f64>,
    /// Plot format
    #[arg(long, value_enum, default_value = "png")]
    format: Format,
    /// Analyse the intact prefix of a recording that was cut short
    #[arg(long)]
    allow_incomplete: bool,
    /// Replace output files that exist (without it, a command that would replace one writes nothing)
    #[arg(long)]
    force: bool,
}

fn main() -> ExitCode {
    let cli: Cli = exit::parse_args();
    let mut out = Printer::stdout();
    let result = match cli.command {
        Command::Diagnose(a) => run_diagnose(a, &mut out),
        Command::Score(a) => run_score(a, &mut out),
        Command::Report(a) => run_report(a, &mut out),
        Command::Calibrate(a) => run_calibrate(a, &mut out),
        Command::Completions(a) => run_completions(a, &mut out),
        Command::Man(a) => run_man(a, &mut out),
    };
    exit::finish(result, &mut out, "crackdiag: error: ")
}

fn options(o: &DiagnoseOpts) -> anyhow::Result<Options> {
    if !(o.false_alarm_rate > 0.0 && o.false_alarm_rate <= 0.5) {
        anyhow::bail!(
            "--false-alarm-rate = {} is out of range: expects a probability in (0, 0.5]",
            o.false_alarm_rate
        );
    }
    Ok(Options {
        method: o.method,
        assume: o.assume,
        convention: o.c45,
        false_alarm_rate: o.false_alarm_rate,
        allow_incomplete: o.allow_incomplete,
        keep_tilts: false,
    })
}

fn run_diagnose(a: DiagnoseArgs, out: &mut Printer) -> anyhow::Result<Status> {
    let mut opts = options(&a.opts)?;
    opts.keep_tilts = a.plot_dir.is_some();
    if let Some(dir) = &a.plot_dir {
        let planned = charts::diagnosis::paths(dir, a.format);
        check_outputs(&planned, a.force)?;
    }
    let rig = a
        .rig
        .as_ref()
        .map(|p| CalibratedRig::read(p).map(|r| (r, p.display().to_string())))
        .transpose()?;
    let (d, analysis) =
        diagnose::diagnose_with(&a.file, &opts, rig.as_ref().map(|(r, p)| (r, p.as_str())))
            .map_err(incomplete_hint)?;
    if let Some(dir) = &a.plot_dir {
        create_output_dir("--plot-dir", dir)?;
        let written = charts::diagnosis::write(&d, &analysis, &opts, dir, a.format)?;
        for p in written {
            eprintln!("wrote {}", p.display());
        }
    }
    if a.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&d)?)?;
    } else {
        write!(out, "{}", crackrig::diagnose::text::summary(&d))?;
    }
    Ok(Status::Success)
}

fn run_calibrate(a: CalibrateArgs, out: &mut Printer) -> anyhow::Result<Status> {
    check_outputs(&[&a.output], a.force)?;
    let files: Vec<&Path> = a.files.iter().map(PathBuf::as_path).collect();
    let outcome = crackrig::calibrate::session::calibrate(&files)?;
    let text = outcome.rig.to_toml();
    crackrig::output::write_atomically(&a.output, |tmp| {
        std::fs::write(tmp, &text).map_err(|e| Error::io(tmp, e))
    })?;
    eprintln!("wrote {}", a.output.display());
    if a.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&outcome.summary())?)?;
    } else {
        write!(out, "{}", outcome.text())?;
    }
    Ok(Status::Success)
}

fn run_completions(a: CompletionsArgs, out: &mut Printer) -> anyhow::Result<Status> {
    write!(out, "{}", shell::completion_script(Cli::command(), a.shell))?;
    Ok(Status::Success)
}

/// The top page on stdout, or every page into `--out DIR`.
fn run_man(a: ManArgs, out: &mut Printer) -> anyhow::Result<Status> {
    shell::man(Cli::command(), &a, out)?;
    Ok(Status::Success)
}

/// A file cut short is refused by default; say how to analyse what is there.
fn incomplete_hint(e: Error) -> Error {
    match e {
        Error::Incomplete { path, problem } => Error::Incomplete {
            path,
            problem: format!("{problem}; --allow-incomplete analyses its intact prefix"),
        },
        other => other,
    }
}

/// The name a flag gives `v` on the command line.
fn value_name(v: impl ValueEnum) -> String {
    v.to_possible_value()
        .map_or_else(String::new, |p| p.get_name().to_string())
}

fn name_of(p: &Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

/// The files `score -o DIR` writes besides its plots.
const SCORE_FILES: [&str; 5] = [
    "results.csv",
    "summary.csv",
    "by-crack.csv",
    "confusion.json",
    "report.md",
];

fn run_score(a: ScoreArgs, out: &mut Printer) -> anyhow::Result<Status> {
    let opts = options(&a.opts)?;
    let depth_ok = a.tol_depth_pp > 0.0 && a.tol_depth_pp.is_finite();
    let location_ok = a.tol_location_pct > 0.0 && a.tol_location_pct <= 100.0;
    if !(depth_ok && location_ok) {
        anyhow::bail!(
            "--tol-depth-pp = {} and --tol-location-pct = {} must be positive (location at most 100 % of the shaft)",
            a.tol_depth_pp,
            a.tol_location_pct
        );
    }
    if let Some(dir) = &a.output {
        let mut planned: Vec<PathBuf> = SCORE_FILES.iter().map(|f| dir.join(f)).collect();
        planned.extend(charts::accuracy::paths(dir));
        check_outputs(&planned, a.force)?;
    }
    let files = score::collect_files(&a.inputs)?;
    if files.is_empty() {
        anyhow::bail!("no .mcap recordings in {:?}", a.inputs);
    }
    let external = a
        .estimates
        .as_ref()
        .map(|p| score::read_estimates(p))
        .transpose()?;
    if let Some(ext) = &external {
        let names: Vec<String> = files.iter().map(|f| name_of(f)).collect();
        let missing = ext.check(&names)?;
        if !missing.is_empty() {
            const SHOWN: usize = 10;
            let more = missing.len().saturating_sub(SHOWN);
            eprintln!(
                "note: {} of {} recordings have no estimate in {} and count as misses: {}{}",
                missing.len(),
                names.len(),
                ext.path,
                missing[..missing.len().min(SHOWN)].join(", "),
                if more > 0 {
                    format!(" and {more} more (all listed in the report)")
                } else {
                    String::new()
                }
            );
        }
    }
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 || jobs > 1024 {
        anyhow::bail!("--jobs = {jobs} is out of range: expects 1 to 1024");
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build()?;
    let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressBar::new(files.len() as u64).with_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} {pos}/{len} files [{bar:40}] eta {eta} {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        )
    } else {
        indicatif::ProgressBar::hidden()
    };
    let tol = Tolerance {
        depth_pp: a.tol_depth_pp,
        location_pct: a.tol_location_pct,
    };
    let scored: Vec<FileScore> = pool.install(|| {
        files
            .par_iter()
            .map(|f| {
                let s = score_one(f, &name_of(f), &opts, external.as_ref(), &tol);
                bar.inc(1);
                s
            })
            .collect()
    });
    bar.finish_and_clear();
    let scores = score::tabulate(scored, tol);
    let title = match &a.estimates {
        Some(p) => format!("Scores of {}", name_of(p)),
        None => format!(
            "crackdiag score: method {}, assuming {}",
            value_name(opts.method),
            opts.assume.name()
        ),
    };
    let md = scores.markdown(&title);
    match &a.output {
        Some(dir) => {
            create_output_dir("--output", dir)?;
            let [results, summary, by_crack, confusion, report_md] =
                SCORE_FILES.map(|f| dir.join(f));
            crackrig::output::write_csv(&results, &scores.files)?;
            crackrig::output::write_csv(&summary, &scores.by_noise)?;
            crackrig::output::write_csv(&by_crack, &scores.by_crack)?;
            crackrig::output::write_text(
                &confusion,
                &(serde_json::to_string_pretty(&scores.confusion)? + "\n"),
            )?;
            crackrig::output::write_text(&report_md, &md)?;
            let plots = charts::accuracy::write(&scores, dir)?;
            eprintln!(
                "scored {} files into {} (results.csv, summary.csv, by-crack.csv, confusion.json, report.md, {})",
                scores.files.len(),
                dir.display(),
                plots
                    .iter()
                    .map(|p| name_of(p))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            write!(out, "{md}")?;
        }
        None => write!(out, "{md}")?,
    }
    Ok(Status::Success)
}

fn score_one(
    f: &Path,
    name: &str,
    opts: &Options,
    external: Option<&score::Estimates>,
    tol: &Tolerance,
) -> FileScore {
    let rec = match Recording::open(f) {
        Ok(r) => r,
        Err(e) => return score::failed(name, f64::NAN, None, e.to_string()),
    };
    let cal = crackrig::analysis::Calibration::from_recording(&rec);
    let shaft_mm = cal.as_ref().map_or(f64::NAN, |c| c.rig.shaft_length * 1e3);
    let noise = cal
        .as_ref()
        .ok()
        .and_then(|c| c.stated_noise_rad_rms)
        .unwrap_or(f64::NAN);
    let truth = match diagnose::truth::read(&rec) {
        Ok(Some(t)) => t,
        Ok(None) => {
            return score::failed(
                name,
                noise,
                None,
                "the file holds no truth to score against".into(),
            );
        }
        Err(e) => return score::failed(name, noise, None, e.to_string()),
    };
    if let Some(ext) = external {
        let e = ext.by_case.get(&score::case_id(name));
        return score::score_external(name, noise, shaft_mm, &truth, e, tol);
    }
    match diagnose::diagnose_recording(&rec, opts, None) {
        Ok((d, _)) => score::score_diagnosis(&d, name, shaft_mm, tol),
        Err(e) => score::failed(name, noise, Some(&truth), e.to_string()),
    }
}

fn run_report(a: ReportArgs, out: &mut Printer) -> anyhow::Result<Status> {
    check_outputs(&charts::vibration::paths(&a.plot_dir, a.format), a.force)?;
    let opts = Options {
        allow_incomplete: a.allow_incomplete,
        keep_tilts: true,
        ..Options::default()
    };
    let (d, analysis) = diagnose::diagnose(&a.file, &opts).map_err(incomplete_hint)?;
    create_output_dir("--plot-dir", &a.plot_dir)?;
    let written = charts::vibration::write(&d, &analysis, &a.plot_dir, a.format, a.orbit_speed_hz)
        .map_err(|e| e.renamed(&[("orbit_speed_hz", "--orbit-speed-hz")]))?;
    for p in written {
        writeln!(out, "{}", p.display())?;
    }
    Ok(Status::Success)
}
