//! The example command line.

use std::path::PathBuf;

use plato_experiments::{CliArgs, Scale, load_preset};

#[test]
fn flags_parse() {
    let a = CliArgs::parse(["--paper", "--out", "x/y", "--seeds", "3", "--resume"]).expect("ok");
    assert!(a.paper && a.resume && !a.serial);
    assert_eq!(a.out, Some(PathBuf::from("x/y")));
    assert_eq!(a.seeds, Some(3));
    assert_eq!(a.scale(), Scale::Paper);
    let b = CliArgs::parse(["--out=z", "--seeds=2", "--serial"]).expect("ok");
    assert_eq!(b.out, Some(PathBuf::from("z")));
    assert_eq!(b.seeds, Some(2));
    assert!(!b.run_options().parallel);
    assert_eq!(
        CliArgs::parse(Vec::<String>::new()).expect("ok").scale(),
        Scale::Quick
    );
}

#[test]
fn bad_flags_are_usage_errors() {
    for args in [
        vec!["--sedes", "3"],
        vec!["--seeds"],
        vec!["--seeds", "zero"],
        vec!["--seeds", "0"],
        vec!["--out"],
        vec!["paper"],
    ] {
        let e = CliArgs::parse(args.clone()).expect_err("bad");
        assert!(
            e.to_string().contains("--paper"),
            "usage shown for {args:?}: {e}"
        );
    }
}

#[test]
fn flags_apply_to_an_experiment() {
    let a = CliArgs::parse(["--seeds", "3", "--out", "somewhere"]).expect("ok");
    let e = a
        .apply(load_preset("forest_camera", Scale::Quick).expect("loads"))
        .expect("ok");
    assert_eq!(e.seeds, vec![0, 1, 2]);
    assert_eq!(e.output, PathBuf::from("somewhere"));
}
