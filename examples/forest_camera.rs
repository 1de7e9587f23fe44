//! PLATO vs DAgger (1-0 schedule) vs supervised learning in the forest with
//! the 5 × 20 camera (the paper's Fig. 3e), at quick scale by default.
//!
//! ```text
//! cargo run --example forest_camera                 # quick: ~2 minutes on 2 cores
//! cargo run --example forest_camera -- --paper      # the paper's protocol (10 methods, hours)
//! cargo run --example forest_camera -- --resume     # continue an interrupted run
//! cargo run --example forest_camera -- --out DIR --seeds N --serial
//! cargo run --example forest_camera -- --shard 0/4  # one shard of a cluster sweep; then --merge
//! ```
//!
//! Writes `records.jsonl`, `records.csv`, `summary.md`, `mttf.svg`,
//! `crashes.svg` and `flight.svg` (a flight of PLATO's final policy, seed 0)
//! into `results/forest_camera/` (or `results/forest_camera_paper/`).

use std::process::ExitCode;

use plato::experiments::{CliArgs, USAGE, run_and_report};
use plato::experiments::{ExperimentError, load_preset, run, write_report};

fn main() -> ExitCode {
    let args = match CliArgs::from_env() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    if args.help {
        println!("forest_camera: PLATO vs DAgger vs supervised, forest, camera\n{USAGE}");
        return ExitCode::SUCCESS;
    }
    match forest_camera(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

fn forest_camera(args: &CliArgs) -> Result<(), ExperimentError> {
    // The preset (TOML compiled into plato-experiments), with --seeds/--out.
    let experiment = args.apply(load_preset("forest_camera", args.scale())?)?;
    // A shard of a cluster sweep (--shard K/N or a Slurm array task), or the
    // merge of finished shards: the generic command line does both.
    if args.merge || args.shard_or_env()?.is_some() {
        return run_and_report(&experiment, "Fig. 3e", args);
    }
    println!(
        "forest_camera ({} scale): {} x {} seeds x {} iterations of {} s flight, \
         {} evaluation flights capped at {} s",
        args.scale().name(),
        experiment
            .arms
            .iter()
            .map(|a| a.label.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        experiment.seeds.len(),
        experiment.iterations(),
        experiment.config.flight_time_s,
        experiment.config.evaluation.flights,
        experiment.config.evaluation.max_flight_time_s,
    );

    // Every (method, seed) job, in parallel, appended to records.jsonl/csv
    // as produced; --resume skips what is already there.
    let report = run(&experiment, &args.run_options())?;

    // Table, summary.md, plots, and a picture of a PLATO flight.
    let plato = experiment
        .arms
        .iter()
        .find(|a| matches!(a.method, plato::algos::Method::Plato { .. }))
        .or(experiment.arms.first())
        .map(|a| a.label.as_str());
    let picture = plato.zip(experiment.seeds.first().copied());
    let out = write_report(&experiment, &report.records, picture)?;
    println!("\n{}", out.summary.to_text());
    if let Some(f) = &out.flight {
        println!(
            "flight picture ({}): {:.1} s, {:.1} m along the forest{}",
            plato.unwrap_or("?"),
            f.flight_time_s,
            f.distance_m,
            if f.failed {
                ", ended in a crash"
            } else {
                ", no crash"
            }
        );
    }
    if report.resume_mismatches > 0 {
        eprintln!(
            "warning: {} re-computed records differ from the stored ones (non-deterministic trainer?)",
            report.resume_mismatches
        );
    }
    println!(
        "{} records ({} reused) in {:.1} s; results in {}/",
        report.records.len(),
        report.reused,
        report.wall_time_s,
        experiment.output.display()
    );
    Ok(())
}
