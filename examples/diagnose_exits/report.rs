//! The diagnosis' files and tables: failures and iterations as CSV, the
//! summary in Markdown.

use std::fmt::Write as _;

use plato::algos::ActionSource;
use plato::experiments::Experiment;

use crate::{BANDS, FailureRow, IterRow, IterStats, Kind, mean_of};

/// A row that belongs to one arm and one training iteration.
trait ArmRow {
    fn arm(&self) -> &str;
    fn iteration(&self) -> usize;
}

impl ArmRow for FailureRow {
    fn arm(&self) -> &str {
        &self.arm
    }
    fn iteration(&self) -> usize {
        self.iteration
    }
}

impl ArmRow for IterRow {
    fn arm(&self) -> &str {
        &self.arm
    }
    fn iteration(&self) -> usize {
        self.iteration
    }
}

/// The rows of `arm` from iteration `from` on.
fn of_arm<'a, R: ArmRow>(rows: &'a [R], arm: &str, from: usize) -> Vec<&'a R> {
    rows.iter()
        .filter(|r| r.arm() == arm && r.iteration() >= from)
        .collect()
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, |v| format!("{v:.4}"))
}

pub(crate) fn failures_csv(rows: &[FailureRow]) -> String {
    let mut s = String::from(
        "arm,seed,iteration,step,since_respawn_steps,outside_band_steps,kind,executed,\
         x_m,track_y_m,dy_m,z_m,vx_m_s,vy_m_s,vz_m_s,lag_steps,dy_before_m,z_before_m,\
         vx_before_m_s,vy_before_m_s,vz_before_m_s,pull_at,pull_window,gap_window_rad_s,\
         collective_window_rad_s,command_forward_m_s,command_sideways_m_s,\
         iteration_mean_lambda,iteration_mean_kl\n",
    );
    for r in rows {
        let (a, b) = (&r.at, &r.before);
        let _ = writeln!(
            s,
            "\"{}\",{},{},{},{},{},{},{:?},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{},{:.3},\
             {:.3},{:.3},{:.3},{:.3},{},{},{},{},{},{},{:.3},{:.4}",
            r.arm,
            r.seed,
            r.iteration,
            r.step,
            r.since_respawn,
            r.outside_band,
            r.kind.name(),
            r.executed,
            a.x,
            r.track_y,
            a.dy,
            a.z,
            a.vx,
            a.vy,
            a.vz,
            r.lag,
            b.dy,
            b.z,
            b.vx,
            b.vy,
            b.vz,
            opt(r.pull_at),
            opt(r.pull_window),
            opt(r.gap_window),
            opt(r.collective_window),
            opt(r.command.map(|c| c[0])),
            opt(r.command.map(|c| c[1])),
            r.mean_lambda,
            r.mean_kl,
        );
    }
    s
}

pub(crate) fn iterations_csv(rows: &[IterRow]) -> String {
    let mut s = String::from(
        "arm,seed,iteration,record_crashes,record_envelope_exits,observed_crashes,\
         observed_exits,unmatched,mean_lambda,mean_teacher_kl,mean_task_cost,mttf_s,steps,\
         mean_pull,share_pull_above_0p9,share_far_lateral,share_high,mean_abs_dy_m\n",
    );
    for r in rows {
        let st = &r.stats;
        let share = |k: usize| k as f64 / st.steps.max(1) as f64;
        let pull = (st.pull_n > 0).then(|| st.pull_sum / st.pull_n as f64);
        let _ = writeln!(
            s,
            "\"{}\",{},{},{},{},{},{},{},{:.3},{:.4},{:.3},{:.2},{},{},{:.4},{:.4},{:.4},{:.3}",
            r.arm,
            r.seed,
            r.iteration,
            r.record.training_crashes,
            r.record.training_envelope_exits,
            r.crashes,
            r.exits,
            r.unmatched,
            r.record.mean_lambda,
            r.record.mean_teacher_kl,
            r.record.mean_task_cost,
            r.record.mttf_s,
            st.steps,
            opt(pull),
            st.pull_high as f64 / st.pull_n.max(1) as f64,
            share(st.far_lateral),
            share(st.high),
            st.abs_dy_sum / st.steps.max(1) as f64,
        );
    }
    s
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

fn cell(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "–".to_string(), |v| format!("{v:.digits$}"))
}

/// Counts per arm, iterations `from..`.
fn counts_table(arms: &[String], f: &[FailureRow], it: &[IterRow], from: usize) -> String {
    let mut s = String::from(
        "| arm | crashes | height exits | lateral exits | both | unmatched | records (crashes + exits) | mean λ | mean KL | mean pull (all steps) | share of steps pull > 0.9 | share of steps \\|dy\\| > 6 m | share of steps z > 2.5 m |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for arm in arms {
        let rows = of_arm(f, arm, from);
        let n = |k: Kind| rows.iter().filter(|r| r.kind == k).count();
        let its = of_arm(it, arm, from);
        let rc: usize = its.iter().map(|r| r.record.training_crashes).sum();
        let re: usize = its.iter().map(|r| r.record.training_envelope_exits).sum();
        let lambda = mean_of(its.iter().map(|r| r.record.mean_lambda));
        let kl = mean_of(its.iter().map(|r| r.record.mean_teacher_kl));
        let (ps, pn, ph) = its.iter().fold((0.0, 0, 0), |(a, b, c), r| {
            (
                a + r.stats.pull_sum,
                b + r.stats.pull_n,
                c + r.stats.pull_high,
            )
        });
        let pull = (pn > 0).then(|| ps / pn as f64);
        let high = (pn > 0).then(|| ph as f64 / pn as f64);
        let steps: usize = its.iter().map(|r| r.stats.steps).sum();
        let share = |g: fn(&IterStats) -> usize| {
            let k: usize = its.iter().map(|r| g(&r.stats)).sum();
            (steps > 0).then(|| k as f64 / steps as f64)
        };
        let _ = writeln!(
            s,
            "| {arm} | {} | {} | {} | {} | {} | {rc} + {re} | {} | {} | {} | {} | {} | {} |",
            n(Kind::Crash),
            n(Kind::Height),
            n(Kind::Lateral),
            n(Kind::HeightAndLateral),
            n(Kind::Unmatched),
            cell(lambda, 0),
            cell(kl, 2),
            cell(pull, 3),
            cell(high, 3),
            cell(share(|s| s.far_lateral), 4),
            cell(share(|s| s.high), 4),
        );
    }
    s
}

/// Geometry of the exits per arm and kind, iterations `from..`.
fn geometry_table(arms: &[String], f: &[FailureRow], from: usize, dt: f64) -> String {
    let mut s = String::from(
        "| arm | kind | n | median \\|dy\\| at exit (m) | median \\|dy\\| 30 steps before (m) | median \\|vy\\| at exit (m/s) | median z 30 steps before (m) | median vz at exit (m/s) | median flight since respawn (s) | median time outside \\|dy\\|<6 m, z<2.5 m (s) | mean pull, 30 steps before | median collective − expert (rad/s) | executed (adaptive/expert/learner) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for arm in arms {
        for kind in [Kind::Crash, Kind::Height, Kind::Lateral] {
            let mut rows = of_arm(f, arm, from);
            rows.retain(|r| r.kind == kind);
            if rows.is_empty() {
                continue;
            }
            let m = |g: fn(&FailureRow) -> f64| median(rows.iter().map(|r| g(r)).collect());
            let ex = |src: ActionSource| rows.iter().filter(|r| r.executed == src).count();
            let _ = writeln!(
                s,
                "| {arm} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {}/{}/{} |",
                kind.name(),
                rows.len(),
                cell(m(|r| r.at.dy.abs()), 2),
                cell(m(|r| r.before.dy.abs()), 2),
                cell(m(|r| r.at.vy.abs()), 2),
                cell(m(|r| r.before.z), 2),
                cell(m(|r| r.at.vz), 2),
                cell(m(|r| r.since_respawn as f64).map(|v| v * dt), 1),
                cell(m(|r| r.outside_band as f64).map(|v| v * dt), 1),
                cell(mean_of(rows.iter().filter_map(|r| r.pull_window)), 3),
                cell(m(|r| r.collective_window.unwrap_or(f64::NAN)), 1),
                ex(ActionSource::Adaptive),
                ex(ActionSource::Expert),
                ex(ActionSource::Learner),
            );
        }
    }
    s
}

/// Failures per iteration, per arm.
fn iteration_table(arms: &[String], f: &[FailureRow], iterations: usize) -> String {
    let mut s = String::from("| arm | kind |");
    for i in 0..iterations {
        let _ = write!(s, " it {i} |");
    }
    s.push_str("\n|---|---|");
    s.push_str(&"---|".repeat(iterations));
    s.push('\n');
    for arm in arms {
        for (name, pick) in [
            ("crash", (|k| k == Kind::Crash) as fn(Kind) -> bool),
            ("exit", Kind::is_exit),
        ] {
            let _ = write!(s, "| {arm} | {name} |");
            for i in 0..iterations {
                let n = f
                    .iter()
                    .filter(|r| &r.arm == arm && r.iteration == i && pick(r.kind))
                    .count();
                let _ = write!(s, " {n} |");
            }
            s.push('\n');
        }
    }
    s
}

pub(crate) fn summary(e: &Experiment, arms: &[String], f: &[FailureRow], it: &[IterRow]) -> String {
    let dt = e.arms.first().map_or(0.03, |a| a.trainer.quadrotor.dt);
    let seeds: Vec<u64> = it.iter().map(|r| r.seed).collect();
    let (lo, hi) = (seeds.iter().min(), seeds.iter().max());
    let mut s = format!(
        "## {} (seeds {}..={}, {} iterations)\n\n### Failures, iterations 1..\n\n",
        e.config.name,
        lo.copied().unwrap_or(0),
        hi.copied().unwrap_or(0),
        e.iterations(),
    );
    s.push_str(&counts_table(arms, f, it, 1));
    s.push_str("\n### Failures, all iterations (0..)\n\n");
    s.push_str(&counts_table(arms, f, it, 0));
    s.push_str("\n### Where and how, iterations 1..\n\n");
    s.push_str(&geometry_table(arms, f, 1, dt));
    s.push_str("\n### Teacher's pull by height, all training steps, iterations 1..\n\n");
    s.push_str(&band_table(arms, it, 1));
    s.push_str("\n### Failures per iteration\n\n");
    s.push_str(&iteration_table(arms, f, e.iterations()));
    s
}

/// The pull and the collectives by height band, all steps of iterations
/// `from..`.
fn band_table(arms: &[String], it: &[IterRow], from: usize) -> String {
    let mut s = String::from(
        "| arm | height band | share of steps | mean pull | mean executed − expert collective (rad/s) | mean learner − expert collective (rad/s) |\n|---|---|---|---|---|---|\n",
    );
    for arm in arms {
        let its = of_arm(it, arm, from);
        let steps: usize = its.iter().map(|r| r.stats.steps).sum();
        for (b, (lo, hi)) in BANDS.iter().enumerate() {
            let sum =
                |g: fn(&IterStats, usize) -> f64| its.iter().map(|r| g(&r.stats, b)).sum::<f64>();
            let n = sum(|s, b| s.bands[b].steps as f64);
            let pn = sum(|s, b| s.bands[b].pull_n as f64);
            let cn = sum(|s, b| s.bands[b].collective_n as f64);
            let ratio = |x: f64, d: f64| (d > 0.0).then(|| x / d);
            let _ = writeln!(
                s,
                "| {arm} | {lo:.1}-{hi:.1} m | {} | {} | {} | {} |",
                cell(ratio(n, steps as f64), 4),
                cell(ratio(sum(|s, b| s.bands[b].pull_sum), pn), 3),
                cell(ratio(sum(|s, b| s.bands[b].executed_sum), cn), 1),
                cell(ratio(sum(|s, b| s.bands[b].learner_sum), cn), 1),
            );
        }
    }
    s
}
