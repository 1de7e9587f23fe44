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

#[test]
fn shard_merge_and_first_seed_flags() {
    let a = CliArgs::parse(["--shard", "1/4", "--resume"]).expect("ok");
    assert_eq!(
        a.shard,
        Some(plato_experiments::Shard::new(1, 4, "t").expect("ok"))
    );
    assert_eq!(a.run_options().shard, a.shard);
    assert_eq!(a.shard_or_env().expect("ok"), a.shard, "the flag wins");
    let m = CliArgs::parse(["--merge"]).expect("ok");
    assert!(m.merge);
    assert_eq!(m.shard_or_env().expect("ok"), None, "a merge runs no shard");
    for args in [
        vec!["--shard", "4/4"],
        vec!["--shard", "x"],
        vec!["--merge", "--shard", "0/2"],
        vec!["--merge", "--resume"],
        vec!["--first-seed", "-1"],
    ] {
        let e = CliArgs::parse(args.clone()).expect_err("bad").to_string();
        assert!(
            e.contains(args[0]) || e.contains(args[args.len() - 2]),
            "{args:?}: {e}"
        );
    }

    // Tuning seeds from 1000, apart from the reporting seeds and folder.
    let preset = || load_preset("forest_camera", Scale::Quick).expect("loads");
    let reporting = preset();
    let t = CliArgs::parse(["--first-seed", "1000"]).expect("ok");
    let tuning = t.apply(preset()).expect("ok");
    let n = reporting.seeds.len() as u64;
    assert_eq!(tuning.seeds, (1000..1000 + n).collect::<Vec<_>>());
    assert_eq!(
        tuning.output,
        PathBuf::from(format!("{}_seeds1000", reporting.output.display()))
    );
    assert_ne!(tuning.config_hash(), reporting.config_hash());
    let t = CliArgs::parse(["--first-seed", "1000", "--seeds", "3", "--out", "o"]).expect("ok");
    let tuning = t.apply(preset()).expect("ok");
    assert_eq!(tuning.seeds, vec![1000, 1001, 1002]);
    assert_eq!(tuning.output, PathBuf::from("o"));
    let t = CliArgs::parse(["--first-seed", &u64::MAX.to_string(), "--seeds", "2"]).expect("ok");
    let e = t.apply(preset()).expect_err("overflow").to_string();
    assert!(e.contains("--first-seed"), "{e}");
}
