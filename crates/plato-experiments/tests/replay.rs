//! `--replay DIR`: a flight of a finished tiny run written as MCAP.

use plato_experiments::{CliArgs, Experiment, ExperimentError, ReplayRequest, run, write_replay};

use crate::common::{TWO_METHODS, quiet, scratch, tiny_toml};

#[test]
fn the_replay_flags_parse_and_are_checked() {
    let a = CliArgs::parse([
        "--replay",
        "results/x",
        "--method",
        "plato(lambda=1)",
        "--seed",
        "3",
        "--iteration",
        "1",
        "--out",
        "f.mcap",
    ])
    .expect("parses");
    let r = a.replay_request().unwrap().expect("a request");
    assert_eq!((r.seed, r.iteration, r.flight), (3, 1, 0));
    assert_eq!(r.out.as_deref(), Some(std::path::Path::new("f.mcap")));
    for bad in [
        vec!["--replay", "d", "--seed", "3", "--iteration", "1"],
        vec!["--method", "m"],
        vec![
            "--replay",
            "d",
            "--method",
            "m",
            "--seed",
            "-1",
            "--iteration",
            "1",
        ],
    ] {
        let e = CliArgs::parse(bad.clone()).unwrap_err();
        assert!(matches!(e, ExperimentError::Usage(_)), "{bad:?}: {e}");
    }
}

#[test]
fn a_flight_of_a_finished_run_is_written_and_matches_its_record() {
    let dir = scratch("replay");
    let experiment = Experiment::from_toml_str(&tiny_toml(TWO_METHODS), "tiny")
        .expect("valid")
        .with_output(&dir);
    let mut options = quiet(false);
    options.save_policies = true;
    run(&experiment, &options).expect("tiny run");
    let out = dir.join("out").join("flight.mcap");
    let request = ReplayRequest {
        dir: dir.clone(),
        method: "plato(lambda=1)".into(),
        seed: 4,
        iteration: 1,
        flight: 1,
        out: Some(out.clone()),
    };
    let r = write_replay(&request).expect("replay");
    let bytes = std::fs::read(&out).unwrap();
    assert_eq!(bytes.len(), r.bytes);
    assert_eq!(&bytes[..5], b"\x89MCAP");
    assert_eq!(r.recorded_flight_time_s, Some(r.flight_time_s));
    assert!(
        r.messages
            .iter()
            .any(|(t, n)| t == "/action" && *n == r.steps as u64)
    );
    // No temporary file is left next to it.
    let names: Vec<_> = std::fs::read_dir(dir.join("out")).unwrap().collect();
    assert_eq!(names.len(), 1);

    // Bad requests are clear errors.
    let wrong = |f: &dyn Fn(&mut ReplayRequest)| {
        let mut q = request.clone();
        f(&mut q);
        write_replay(&q).unwrap_err().to_string()
    };
    assert!(wrong(&|q| q.method = "nope".into()).contains("one of plato(lambda=1)"));
    assert!(wrong(&|q| q.iteration = 0).contains("final policy"));
    assert!(wrong(&|q| q.flight = 2).contains("0..2"));
    assert!(wrong(&|q| q.seed = 9).contains("seed9"));
    assert!(wrong(&|q| q.dir = dir.join("missing")).contains("missing"));
}
