//! A minimal command line for the examples (no external parser):
//! `--paper`, `--out DIR`, `--seeds N`, `--first-seed K`, `--resume`,
//! `--serial`, `--shard K/N`, `--merge`, `--help`, and for the generic
//! `experiment` example `--config FILE` / `--preset NAME` / `--claims DIR`
//! / `--replay DIR --method NAME --seed S --iteration I [--flight F]`.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::config::{Experiment, SeedSpec};
use crate::error::ExperimentError;
use crate::merge::merge;
use crate::presets::{Scale, preset};
use crate::replay::ReplayRequest;
use crate::report::write_report;
use crate::run_report::RunReport;
use crate::runner::{RunOptions, run};
use crate::shard::Shard;
use crate::summary::Summary;

/// Help text.
pub const USAGE: &str = "\
options:
  --paper      paper scale (10 seeds, 10 iterations of 2 min, 20 evaluation flights); default: quick
  --out DIR    output folder (default: the preset's, results/<name> or results/<name>_paper)
  --seeds N    use seeds 0..N instead of the preset's
  --first-seed K
               seeds from K: K..K+N with --seeds N, else K + the preset's seed count;
               the default output folder becomes <default>_seeds<K> (e.g. tuning runs with
               --first-seed 1000 never overwrite the reporting runs on seeds 0..)
  --resume     continue an interrupted run in the output folder (same configuration)
  --serial     run the jobs one after another instead of in parallel
  --shard K/N  run only shard K of N (0 <= K < N): the jobs numbered j = K mod N in
               canonical order (methods, then seeds), into records.shard-K-of-N.* in the
               output folder; no summary (see --merge). Default: a Slurm array task's
               shard, K = SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN (MIN 0 if unset),
               N = SLURM_ARRAY_TASK_COUNT, when ID and COUNT are set. With --resume:
               resume that shard
  --merge      merge the finished shards in the output folder (every job exactly once,
               same configuration) into records.jsonl/csv, summary.md and plots
  --config F   (example `experiment` only) run the experiment file F
  --preset P   (example `experiment` only) run preset P
  --report D   write summary.md and the plots of the run in folder D again (no training)
  --lambda-rule D  apply the paper's rule for lambda to the tuning run in folder D
               (largest lambda before the teacher's task cost rises by 10 %; no training)
  --claims D   check the paper's claims on the finished run in folder D (no training);
               prints each comparison (BETTER/LEVEL/WORSE/INCONCLUSIVE, 10 % margin) and
               whether the claim holds (PASS/FAIL/INCONCLUSIVE/N/A) with 95 % intervals,
               writes D/claims.md
  --primary L  (with --claims) check the claims about the PLATO arm labelled L instead of
               the first PLATO arm; writes D/claims.<L, with every character outside
               [A-Za-z0-9._=-] as _>.md (as the policy files are named)
  --replay D --method NAME --seed S --iteration I [--flight F] [--out FILE.mcap]
               re-fly evaluation flight F (default 0) of the saved policy of method NAME
               (its label in the records, e.g. plato(lambda=100)), seed S, iteration I (the
               final one: only final policies are saved) of the run in folder D, and write
               it as an MCAP recording for Foxglove (default
               D/replays/<label>-seed<S>-iteration<I>-flight<F>.mcap; see docs/replay.md)
  --help       print this text";

/// Parsed command-line options.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct CliArgs {
    /// `--paper`: paper scale.
    pub paper: bool,
    /// `--out DIR`.
    pub out: Option<PathBuf>,
    /// `--seeds N`.
    pub seeds: Option<usize>,
    /// `--resume`.
    pub resume: bool,
    /// `--serial`.
    pub serial: bool,
    /// `--help`.
    pub help: bool,
    /// `--config FILE`: an experiment file.
    pub config: Option<PathBuf>,
    /// `--preset NAME`: a preset.
    pub preset: Option<String>,
    /// `--claims DIR`: check the paper's claims on the run in `DIR`
    /// instead of training (see [`check_claims`](crate::check_claims)).
    pub claims: Option<PathBuf>,
    /// `--primary LABEL`: with `--claims`, the PLATO arm the claims are
    /// about (see [`ClaimOptions::primary`](crate::ClaimOptions)).
    pub primary: Option<String>,
    /// `--lambda-rule DIR`: apply the paper's rule for `λ` to the tuning
    /// run in `DIR` instead of training (see [`choose_lambda`](crate::choose_lambda)).
    pub lambda_rule: Option<PathBuf>,
    /// `--report DIR`: write the summary and plots of the run in `DIR`
    /// again (see [`rewrite_report`](crate::rewrite_report)).
    pub report: Option<PathBuf>,
    /// `--first-seed K`: seeds from `K`.
    pub first_seed: Option<u64>,
    /// `--shard K/N`: run one shard.
    pub shard: Option<Shard>,
    /// `--merge`: merge finished shards.
    pub merge: bool,
    /// `--replay DIR`: write a flight of the run in `DIR` as MCAP (see
    /// [`replay_request`](Self::replay_request)).
    pub replay: Option<PathBuf>,
    /// `--method NAME` (with `--replay`): the method's label.
    pub method: Option<String>,
    /// `--seed S` (with `--replay`): the run's seed.
    pub seed: Option<u64>,
    /// `--iteration I` (with `--replay`): the policy's iteration.
    pub iteration: Option<usize>,
    /// `--flight F` (with `--replay`): the evaluation flight (default 0).
    pub flight: Option<usize>,
}

impl CliArgs {
    /// Parses arguments (without the program name). `--out=DIR` and
    /// `--seeds=N` are accepted too.
    ///
    /// # Errors
    /// [`ExperimentError::Usage`] for an unknown flag, a missing or invalid
    /// value.
    pub fn parse<I, S>(args: I) -> Result<Self, ExperimentError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut out = CliArgs::default();
        let mut it = args.into_iter().map(Into::into);
        while let Some(arg) = it.next() {
            let (flag, inline) = match arg.split_once('=') {
                Some((f, v)) if f.starts_with("--") => (f.to_string(), Some(v.to_string())),
                _ => (arg.clone(), None),
            };
            let mut value = |name: &str| -> Result<String, ExperimentError> {
                match inline.clone().or_else(|| it.next()) {
                    Some(v) if !v.is_empty() => Ok(v),
                    _ => Err(ExperimentError::Usage(format!(
                        "{name} needs a value\n{USAGE}"
                    ))),
                }
            };
            match flag.as_str() {
                "--paper" => out.paper = true,
                "--resume" => out.resume = true,
                "--serial" => out.serial = true,
                "--help" | "-h" => out.help = true,
                "--out" => out.out = Some(PathBuf::from(value("--out")?)),
                "--config" => out.config = Some(PathBuf::from(value("--config")?)),
                "--preset" => out.preset = Some(value("--preset")?),
                "--claims" => out.claims = Some(PathBuf::from(value("--claims")?)),
                "--primary" => out.primary = Some(value("--primary")?),
                "--report" => out.report = Some(PathBuf::from(value("--report")?)),
                "--lambda-rule" => {
                    out.lambda_rule = Some(PathBuf::from(value("--lambda-rule")?));
                }
                "--merge" => out.merge = true,
                "--replay" | "--method" | "--seed" | "--iteration" | "--flight" => {
                    let v = value(&flag)?;
                    out.set_replay_flag(&flag, v)?;
                }
                "--shard" => out.shard = Some(Shard::parse(&value("--shard")?)?),
                "--first-seed" => {
                    let v = value("--first-seed")?;
                    out.first_seed = Some(v.parse().map_err(|_| {
                        ExperimentError::Usage(format!(
                            "--first-seed {v}: expected a non-negative integer\n{USAGE}"
                        ))
                    })?);
                }
                "--seeds" => {
                    let v = value("--seeds")?;
                    let n: usize = v.parse().map_err(|_| {
                        ExperimentError::Usage(format!(
                            "--seeds {v}: expected a positive integer\n{USAGE}"
                        ))
                    })?;
                    if n == 0 {
                        return Err(ExperimentError::Usage(format!(
                            "--seeds 0: expected at least one seed\n{USAGE}"
                        )));
                    }
                    out.seeds = Some(n);
                }
                other => {
                    return Err(ExperimentError::Usage(format!(
                        "unknown argument `{other}`\n{USAGE}"
                    )));
                }
            }
        }
        out.check_combinations()?;
        Ok(out)
    }

    /// The flags that only make sense together (or apart).
    fn check_combinations(&self) -> Result<(), ExperimentError> {
        self.replay_request()?;
        if self.merge && (self.shard.is_some() || self.resume) {
            return Err(ExperimentError::Usage(format!(
                "--merge combines finished shards: it takes no --shard or --resume\n{USAGE}"
            )));
        }
        if self.primary.is_some() && self.claims.is_none() {
            return Err(ExperimentError::Usage(format!(
                "--primary names the PLATO arm of --claims DIR: it needs --claims\n{USAGE}"
            )));
        }
        Ok(())
    }

    /// Sets one of the flags of `--replay` to `v`.
    fn set_replay_flag(&mut self, flag: &str, v: String) -> Result<(), ExperimentError> {
        let number = |v: &str| -> Result<u64, ExperimentError> {
            v.parse().map_err(|_| {
                ExperimentError::Usage(format!(
                    "{flag} {v}: expected a non-negative integer\n{USAGE}"
                ))
            })
        };
        let index = |v: &str| -> Result<usize, ExperimentError> {
            usize::try_from(number(v)?)
                .map_err(|_| ExperimentError::Usage(format!("{flag} {v}: too large\n{USAGE}")))
        };
        match flag {
            "--replay" => self.replay = Some(PathBuf::from(v)),
            "--method" => self.method = Some(v),
            "--seed" => self.seed = Some(number(&v)?),
            "--iteration" => self.iteration = Some(index(&v)?),
            _ => self.flight = Some(index(&v)?),
        }
        Ok(())
    }

    /// The flight to replay with `--replay DIR`: `None` without it; `--out`
    /// is then the MCAP file.
    ///
    /// # Errors
    /// [`ExperimentError::Usage`] if `--replay` lacks `--method`, `--seed`
    /// or `--iteration`, or if one of those (or `--flight`) is given
    /// without `--replay`.
    pub fn replay_request(&self) -> Result<Option<ReplayRequest>, ExperimentError> {
        let Some(dir) = &self.replay else {
            if self.method.is_some()
                || self.seed.is_some()
                || self.iteration.is_some()
                || self.flight.is_some()
            {
                return Err(ExperimentError::Usage(format!(
                    "--method, --seed, --iteration and --flight go with --replay DIR\n{USAGE}"
                )));
            }
            return Ok(None);
        };
        let (Some(method), Some(seed), Some(iteration)) =
            (self.method.clone(), self.seed, self.iteration)
        else {
            return Err(ExperimentError::Usage(format!(
                "--replay {} needs --method NAME, --seed S and --iteration I\n{USAGE}",
                dir.display()
            )));
        };
        Ok(Some(ReplayRequest {
            dir: dir.clone(),
            method,
            seed,
            iteration,
            flight: self.flight.unwrap_or(0),
            out: self.out.clone(),
        }))
    }

    /// Parses `std::env::args()` (skipping the program name).
    ///
    /// # Errors
    /// As [`parse`](Self::parse).
    pub fn from_env() -> Result<Self, ExperimentError> {
        Self::parse(std::env::args().skip(1))
    }

    /// The preset scale.
    pub fn scale(&self) -> Scale {
        if self.paper {
            Scale::Paper
        } else {
            Scale::Quick
        }
    }

    /// Applies `--seeds`, `--first-seed` and `--out` to `experiment`.
    /// (`--replay` reads a finished run: handle it first.)
    /// With `--first-seed K` and no `--out`, the output folder is the
    /// default one with `_seeds<K>` appended (`results/forest_camera_seeds1000`).
    ///
    /// # Errors
    /// [`ExperimentError::Invalid`] for too many seeds;
    /// [`ExperimentError::Usage`] if `--claims` was given (it checks a
    /// finished run: handle it before applying flags to an experiment) or
    /// if the seeds from `--first-seed` overflow.
    pub fn apply(&self, mut experiment: Experiment) -> Result<Experiment, ExperimentError> {
        if let Some(dir) = self
            .claims
            .as_ref()
            .or(self.lambda_rule.as_ref())
            .or(self.report.as_ref())
            .or(self.replay.as_ref())
        {
            return Err(ExperimentError::Usage(format!(
                "--claims / --lambda-rule / --report / --replay {}: read a finished run \
                 without training; use `cargo run --example experiment -- --claims DIR` \
                 (or --lambda-rule DIR, --report DIR, --replay DIR ...)",
                dir.display()
            )));
        }
        match self.first_seed {
            Some(base) => {
                let count = self.seeds.unwrap_or(experiment.seeds.len());
                if base.checked_add(count as u64 - 1).is_none() {
                    return Err(ExperimentError::Usage(format!(
                        "--first-seed {base}: seeds {base}.. ({count} of them) overflow 64 bits"
                    )));
                }
                let spec = SeedSpec::Range { count, base };
                experiment.seeds = spec.seeds()?;
                experiment.config.seeds = spec;
                if self.out.is_none() {
                    let mut name = experiment.output.as_os_str().to_owned();
                    name.push(format!("_seeds{base}"));
                    experiment = experiment.with_output(PathBuf::from(name));
                }
            }
            None => {
                if let Some(n) = self.seeds {
                    experiment = experiment.with_seed_count(n)?;
                }
            }
        }
        if let Some(out) = &self.out {
            experiment = experiment.with_output(out.clone());
        }
        Ok(experiment)
    }

    /// The shard to run: `--shard`, else a Slurm array task's (see
    /// [`Shard::from_env`]), else none. `--merge` runs no shard.
    ///
    /// # Errors
    /// As [`Shard::from_env`].
    pub fn shard_or_env(&self) -> Result<Option<Shard>, ExperimentError> {
        if self.merge {
            return Ok(None);
        }
        match self.shard {
            Some(s) => Ok(Some(s)),
            None => Shard::from_env(),
        }
    }

    /// Run options: resume, serial and shard from the flags (the shard of
    /// `--shard` only: see [`shard_or_env`](Self::shard_or_env)); progress
    /// bar and policy saving on.
    pub fn run_options(&self) -> RunOptions {
        RunOptions {
            resume: self.resume,
            parallel: !self.serial,
            shard: self.shard,
            ..RunOptions::default()
        }
    }
}

/// The whole of a preset example: parse the command line, load preset
/// `name` at the requested scale, run it (resumable, parallel), print the
/// summary table, and write `summary.md`, `mttf.svg`, `crashes.svg` and a
/// picture of a flight of the first method's policy (first seed) into the
/// output folder. Returns the process exit code (2 for usage errors, 1 for
/// other failures).
pub fn run_preset_example(name: &str) -> ExitCode {
    let args = match CliArgs::from_env() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    if args.help {
        println!("example {name}: the paper's `{name}` experiment\n{USAGE}");
        return ExitCode::SUCCESS;
    }
    if let Some(dir) = &args.claims {
        return crate::claims::run_claims_command(dir, args.primary.as_deref());
    }
    if let Some(dir) = &args.lambda_rule {
        return crate::lambda_rule::run_lambda_rule_command(dir);
    }
    if let Some(dir) = &args.report {
        return crate::report::run_report_command(dir);
    }
    if let Ok(Some(request)) = args.replay_request() {
        return crate::replay::run_replay_command(&request);
    }
    if args.config.is_some() || args.preset.is_some() {
        eprintln!("--config and --preset are for the `experiment` example\n{USAGE}");
        return ExitCode::from(2);
    }
    match run_preset(name, &args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

/// Runs preset `name` with `args` and writes its report (see
/// [`run_preset_example`]).
///
/// # Errors
/// Any error of loading, running or writing.
pub fn run_preset(name: &str, args: &CliArgs) -> Result<(), ExperimentError> {
    let p = preset(name)?;
    let experiment = args.apply(p.load(args.scale())?)?;
    let what = format!("{}, {} scale", p.figure, args.scale().name());
    run_and_report(&experiment, &what, args)
}

/// Runs `experiment` (with `args`' run options), prints the summary table
/// and writes the report files into its output folder (see
/// [`run_preset_example`]). `what` is printed after the name.
///
/// # Errors
/// Any error of running or writing.
pub fn run_and_report(
    experiment: &Experiment,
    what: &str,
    args: &CliArgs,
) -> Result<(), ExperimentError> {
    println!(
        "{} ({what}): {} methods x {} seeds x {} iterations of {} s -> {}",
        experiment.config.name,
        experiment.arms.len(),
        experiment.seeds.len(),
        experiment.iterations(),
        experiment.config.flight_time_s,
        experiment.output.display()
    );
    let Some(report) = run_or_merge(experiment, args)? else {
        return Ok(());
    };
    let picture = experiment
        .arms
        .first()
        .zip(experiment.seeds.first())
        .map(|(a, s)| (a.label.as_str(), *s));
    let out = write_report(experiment, &report.records, picture)?;
    println!("\n{}", out.summary.to_text());
    println!("{}", out.summary.wall_text());
    if let Some(f) = &out.flight {
        println!(
            "flight picture: {:.1} s, {:.1} m{}",
            f.flight_time_s,
            f.distance_m,
            if f.failed {
                ", ended in a crash"
            } else {
                ", reached the cap"
            }
        );
    }
    println!("wall time {:.1} s; wrote:", report.wall_time_s);
    for f in [
        experiment.output.join(crate::records::JSONL_FILE),
        experiment.output.join(crate::records::CSV_FILE),
    ]
    .iter()
    .chain(&out.files)
    {
        println!("  {}", f.display());
    }
    Ok(())
}

/// The run (or the shard, or the merge with `--merge`) of
/// [`run_and_report`]: the report of a run or a merge; `None` after a shard
/// (which writes no summary), its records and wall-clock table printed.
fn run_or_merge(
    experiment: &Experiment,
    args: &CliArgs,
) -> Result<Option<RunReport>, ExperimentError> {
    if args.merge {
        let report = merge(experiment)?;
        println!(
            "merged the shards: {} records of {} jobs",
            report.records.len(),
            experiment.job_count()
        );
        return Ok(Some(report));
    }
    let options = RunOptions {
        shard: args.shard_or_env()?,
        ..args.run_options()
    };
    let report = run(experiment, &options)?;
    if report.reused > 0 || report.regenerated_jobs > 0 {
        println!(
            "resumed: {} stored records reused, {} computed ({} mismatches), {} jobs re-run \
             for a missing policy",
            report.reused, report.computed, report.resume_mismatches, report.regenerated_jobs
        );
    }
    let Some(shard) = options.shard else {
        return Ok(Some(report));
    };
    let files = shard.record_files(&experiment.output);
    println!(
        "shard {shard}: {} records in {}\n\n{}\nwall time {:.1} s; once every shard is \
         done, run the same command with --merge (instead of --shard) to write \
         records.jsonl, summary.md and the plots",
        report.records.len(),
        files.jsonl.display(),
        Summary::new(Some(experiment), &report.records, crate::report::LEVEL).wall_text(),
        report.wall_time_s
    );
    Ok(None)
}
