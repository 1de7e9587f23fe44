//! Record files: non-finite values round-trip, corrupt lines are named.

use plato_algos::IterationRecord;
use plato_experiments::same_result;
use plato_experiments::{JSONL_FILE, RecordWriter, json_line};

use plato_experiments::run_with;

use crate::common::{Cheap, quiet, record, scratch};

/// A record with NaN and infinities in scalar and list fields.
fn non_finite(iteration: usize) -> IterationRecord {
    let mut r = record("plato(lambda=1)", 3, iteration, f64::NAN);
    r.mean_teacher_kl = f64::INFINITY;
    r.training_loss = f64::NEG_INFINITY;
    r.eval_flight_times_s = vec![1.0, f64::NAN, f64::INFINITY];
    r.eval_distances_m = vec![f64::NEG_INFINITY, 0.5, 2.0];
    r.wall_fit_s = f64::NAN;
    r
}

fn bits(r: &IterationRecord) -> Vec<u64> {
    let mut v = vec![
        r.beta,
        r.learner_fraction,
        r.mean_task_cost,
        r.mttf_s,
        r.mttf_std_s,
        r.mean_teacher_kl,
        r.training_loss,
        r.wall_time_s,
        r.wall_fit_s,
    ];
    v.extend(&r.eval_flight_times_s);
    v.extend(&r.eval_distances_m);
    v.into_iter().map(f64::to_bits).collect()
}

/// `r` written to a records file and read back.
fn round_trip(r: &IterationRecord) -> IterationRecord {
    let dir = scratch(&format!("roundtrip-{}", r.method));
    plato_experiments::write_records(&dir, std::slice::from_ref(r)).expect("writes");
    let mut read = plato_experiments::read_jsonl(&dir.join(JSONL_FILE)).expect("reads");
    assert_eq!(read.records.len(), 1, "the record is not dropped");
    read.records.remove(0)
}

#[test]
fn non_finite_values_round_trip_and_are_never_null() {
    let r = non_finite(0);
    let line = json_line(&r).expect("encodes");
    assert!(!line.contains("null"), "{line}");
    assert!(line.contains("\"NaN\"") && line.contains("\"inf\"") && line.contains("\"-inf\""));
    let back = round_trip(&r);
    assert_eq!(bits(&back), bits(&r));
    assert!(same_result(&back, &r), "a NaN record equals itself");
    // A finite record is written as before (plain numbers).
    let plain = record("m", 1, 0, 2.5);
    let line = json_line(&plain).expect("encodes");
    assert_eq!(line, serde_json::to_string(&plain).expect("json"));
    assert_eq!(round_trip(&plain), plain);
    // A label spelled like a special value stays a label.
    let odd = record("NaN", 1, 0, 2.5);
    assert_eq!(round_trip(&odd).method, "NaN");
}

#[test]
fn non_finite_records_in_the_middle_and_at_the_end_of_a_file_are_read_back() {
    let dir = scratch("nonfinite-file");
    plato_experiments::write_records(&dir, &[non_finite(0), record("m", 1, 0, 1.0)])
        .expect("writes");
    {
        let mut w = RecordWriter::append(&dir).expect("opens");
        w.write(&non_finite(1)).expect("appends");
    }
    let read = plato_experiments::read_jsonl(&dir.join(JSONL_FILE)).expect("readable");
    assert!(!read.dropped_partial_line, "the last record is not dropped");
    assert_eq!(read.records.len(), 3);
    assert_eq!(bits(&read.records[0]), bits(&non_finite(0)));
    assert_eq!(bits(&read.records[2]), bits(&non_finite(1)));
    // Files written before the encoding stored non-finite values as null:
    // such records are read (as NaN), not refused or dropped.
    let legacy = serde_json::to_string(&non_finite(0)).expect("json");
    assert!(legacy.contains("null"));
    let path = dir.join("legacy.jsonl");
    std::fs::write(&path, format!("{legacy}\n{legacy}\n")).expect("write");
    let read = plato_experiments::read_jsonl(&path).expect("legacy readable");
    assert_eq!(read.records.len(), 2);
    assert!(read.records[1].mttf_s.is_nan() && read.records[1].mean_teacher_kl.is_nan());
}

#[test]
fn a_corrupt_line_is_an_error_naming_the_file_and_the_line() {
    let dir = scratch("corrupt-line");
    let good = json_line(&record("m", 1, 0, 1.0)).expect("e");
    let path = dir.join(JSONL_FILE);
    for (text, line) in [
        (format!("{good}\n{{\"method\": 3}}\n{good}\n"), 2),
        // A complete last line is not an interrupted write: refused too.
        (format!("{good}\n{good}\n{}\n", &good[..10]), 3),
    ] {
        std::fs::write(&path, text).expect("write");
        let msg = plato_experiments::read_jsonl(&path)
            .expect_err("corrupt")
            .to_string();
        assert!(msg.contains(&format!("records.jsonl:{line}:")), "{msg}");
        assert!(msg.contains("corrupt record line"), "{msg}");
    }
    // A last line without its line break is an interrupted write: dropped.
    std::fs::write(&path, format!("{good}\n{}", &good[..10])).expect("write");
    let read = plato_experiments::read_jsonl(&path).expect("readable");
    assert!(read.dropped_partial_line);
    assert_eq!(read.records.len(), 1);
}

#[test]
fn a_finished_run_with_a_nan_in_a_middle_record_resumes() {
    let dir = scratch("nan-resume");
    let e = crate::runner::experiment(&dir);
    let exec = Cheap { nan_seed: Some(3) };
    let first = run_with(&e, &quiet(false), &exec).expect("runs");
    assert!(
        first.records[0].mttf_s.is_nan(),
        "the first record has a NaN MTTF"
    );
    let again = run_with(&e, &quiet(true), &exec).expect("resumes");
    assert_eq!(
        (again.reused, again.computed, again.skipped_jobs),
        (8, 0, 4)
    );
    assert_eq!(again.resume_mismatches, 0);
    assert!(
        again.records[0].mttf_s.is_nan(),
        "the NaN is kept, not lost"
    );
}
