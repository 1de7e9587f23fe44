//! What a run or a merge did: [`RunReport`].

use std::path::PathBuf;

use plato_algos::IterationRecord;

/// What a run (or a merge of shards) did.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// The output folder.
    pub output: PathBuf,
    /// All records of the experiment, in canonical order (methods, seeds,
    /// iterations).
    pub records: Vec<IterationRecord>,
    /// Records read back from the folder (resume).
    pub reused: usize,
    /// Records computed and written in this run.
    pub computed: usize,
    /// Jobs skipped because all their iterations were stored.
    pub skipped_jobs: usize,
    /// Re-computed iterations of partially stored jobs whose record
    /// differed from the stored one (0 for a deterministic trainer).
    pub resume_mismatches: usize,
    /// Jobs whose records were all stored but whose side files (the saved
    /// policy) were missing or unreadable, re-run to regenerate them.
    pub regenerated_jobs: usize,
    /// Whether a trailing incomplete line was dropped from the stored records.
    pub dropped_partial_line: bool,
    /// Planned work of this run's jobs (all of them, or the shard's), in
    /// control steps: see [`iteration_work_steps`](crate::iteration_work_steps).
    pub work_total_steps: u64,
    /// Part of [`work_total_steps`](Self::work_total_steps) already done when
    /// the run started (jobs skipped on resume).
    pub work_done_at_start_steps: u64,
    /// Wall-clock time of the run (s).
    pub wall_time_s: f64,
}
