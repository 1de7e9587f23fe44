//! Reports written again from a finished folder (`--report DIR`).

use plato_experiments::{Experiment, run};
use plato_experiments::{JSONL_FILE, read_jsonl};
use plato_experiments::{SUMMARY_FILE, rewrite_report, write_report};

use crate::common::{TWO_METHODS, quiet, scratch, tiny_toml};

#[test]
fn a_finished_folder_is_reported_again_identically() {
    let dir = scratch("report-again");
    let experiment = Experiment::from_toml_str(&tiny_toml(TWO_METHODS), "tiny")
        .expect("valid")
        .with_output(&dir);
    run(&experiment, &quiet(false)).expect("tiny run");
    let records = read_jsonl(&dir.join(JSONL_FILE)).unwrap().records;
    write_report(&experiment, &records, None).expect("report");
    let first = std::fs::read_to_string(dir.join(SUMMARY_FILE)).unwrap();
    let panels = std::fs::read_to_string(dir.join("panels.svg")).unwrap();
    std::fs::remove_file(dir.join(SUMMARY_FILE)).unwrap();
    std::fs::remove_file(dir.join("panels.svg")).unwrap();
    let again = rewrite_report(&dir).expect("reported again");
    assert_eq!(
        std::fs::read_to_string(dir.join(SUMMARY_FILE)).unwrap(),
        first
    );
    assert_eq!(
        std::fs::read_to_string(dir.join("panels.svg")).unwrap(),
        panels
    );
    assert!(again.files.iter().any(|f| f.ends_with(SUMMARY_FILE)));
    // No diagnostics measured: no diagnostics section.
    assert!(!first.contains("Learning diagnostics"));
    // A folder without records is refused, naming the file.
    let empty = scratch("report-empty");
    let e = rewrite_report(&empty).unwrap_err().to_string();
    assert!(e.contains(JSONL_FILE), "{e}");
}

#[test]
fn diagnostics_get_their_own_table() {
    let dir = scratch("report-diagnostics");
    let toml = format!(
        "{}\n[trainer.diagnostics]\nevery_steps = 10\nown_flights = 1\n",
        tiny_toml(TWO_METHODS)
    );
    let experiment = Experiment::from_toml_str(&toml, "tiny")
        .expect("valid")
        .with_output(&dir);
    run(&experiment, &quiet(false)).expect("tiny run");
    let report = rewrite_report(&dir).expect("reported");
    let text = std::fs::read_to_string(dir.join(SUMMARY_FILE)).unwrap();
    assert!(text.contains("## Learning diagnostics"), "{text}");
    // One row per method and iteration.
    let rows = text
        .lines()
        .skip_while(|l| !l.starts_with("## Learning diagnostics"))
        .filter(|l| l.starts_with("| ") && !l.starts_with("| method") && !l.starts_with("| ---"))
        .count();
    assert_eq!(rows, report.summary.rows.len());
}
