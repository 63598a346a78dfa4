//! Plans a batch of jerk-limited problems read from a text file and prints one duration per line
//! (`error: ...` when planning fails), with the planning-time statistics per number of degrees of freedom on stderr. Used by the peer
//! comparison `benches/peer/compare_ruckig.py`.
//!
//! Input: one problem per line, `dof` then for each degree of freedom the nine numbers
//! `p0 v0 a0 pf vf af v_max a_max j_max`.

#![allow(clippy::needless_range_loop)] // index loops read more clearly in these checks

use kinesight_trajectory::JointTrajectory;
use kinesight_trajectory::otg::{DofLimits, DofState, JerkLimitedTrajectory, OtgInput, Planner};
use std::collections::BTreeMap;
use std::io::{BufRead, Write};
use std::time::Instant;

fn main() {
    let path = std::env::args().nth(1).expect("usage: otg_batch PROBLEMS.txt");
    let file = std::fs::File::open(&path).expect("cannot open the problem file");
    let mut inputs = Vec::new();
    for line in std::io::BufReader::new(file).lines() {
        let line = line.expect("read error");
        let x: Vec<f64> = line.split_whitespace().map(|s| s.parse().expect("number")).collect();
        if x.is_empty() {
            continue;
        }
        let n = x[0] as usize;
        let mut input = OtgInput::new(n, DofLimits::symmetric(1.0, 1.0, 1.0));
        for i in 0..n {
            let r = &x[1 + 9 * i..1 + 9 * (i + 1)];
            input.current[i] = DofState::new(r[0], r[1], r[2]);
            input.target[i] = DofState::new(r[3], r[4], r[5]);
            input.limits[i] = DofLimits::symmetric(r[6], r[7], r[8]);
        }
        inputs.push(input);
    }
    let mut out = std::io::BufWriter::new(std::io::stdout());
    // one planner and trajectory per number of degrees of freedom, reused (as in a control loop)
    let mut planners: BTreeMap<usize, (Planner, JerkLimitedTrajectory, Vec<f64>)> = BTreeMap::new();
    for input in &inputs {
        let n = input.dof();
        let (planner, traj, times) = planners
            .entry(n)
            .or_insert_with(|| (Planner::new(n), JerkLimitedTrajectory::new(n), Vec::new()));
        let start = Instant::now();
        let result = planner.plan(input, traj);
        times.push(start.elapsed().as_secs_f64() * 1e6);
        match result {
            Ok(()) => writeln!(out, "{:.17e}", traj.duration()).unwrap(),
            Err(e) => writeln!(out, "error: {e}").unwrap(),
        }
    }
    for (n, (_, _, times)) in &mut planners {
        times.sort_by(f64::total_cmp);
        let mean = times.iter().sum::<f64>() / times.len() as f64;
        let p999 = times[((times.len() - 1) as f64 * 0.999) as usize];
        eprintln!(
            "ours {n}-dof: mean {mean:.2} us, p99.9 {p999:.2} us, max {:.2} us over {} problems",
            times[times.len() - 1],
            times.len()
        );
    }
}
