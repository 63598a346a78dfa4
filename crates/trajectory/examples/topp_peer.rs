//! Time-optimal parameterisation of the 6-dof Puma 560 benchmark path (100 grid points, torque
//! and velocity limits of Table 4.5): prints our traversal times and timings (the SOCP and the
//! reachability analysis), and writes the grid and path coefficients to a text file for the
//! TOPP-RA comparison (`benches/peer/compare_toppra.py`).
//!
//! `cargo run --release -p kinesight-trajectory --example topp_peer -- OUT.txt [interpolation|collocation]`
//! (environment: `KT_POINTS` grid points, `KT_VELOCITY_SCALE` velocity limits scale, `TOPP_TOLERANCE`;
//! `KT_RANDOM_CASE=N`: instead, random problem N of `many_random_paths_match_the_socp` (seed 7)
//! without its acceleration limits, which the toppra script does not pass on)

#![allow(clippy::needless_range_loop)] // index loops read more clearly in these checks

use kinesight_robot::description;

#[path = "../tests/common/topp_problems.rs"]
mod topp_problems;

use kinesight_trajectory::topp::{Discretization, PathDynamics, ToppOptions, parameterize};
use kinesight_trajectory::topp_ra::ReachabilityPlanner;
use std::io::Write;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let out = args.next().unwrap_or_else(|| "topp_problem.txt".into());
    let scheme = match args.next().as_deref() {
        Some("collocation") => Discretization::Collocation,
        _ => Discretization::Interpolation,
    };
    let robot = description::load("puma560").expect("puma560");
    let random_case: Option<usize> =
        std::env::var("KT_RANDOM_CASE").ok().and_then(|v| v.parse().ok());
    let (path, limits, default_points) = match random_case {
        Some(case) => {
            use rand::SeedableRng;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
            let mut problem = None;
            for k in 0..=case {
                problem = Some(topp_problems::random_path(&mut rng, k));
            }
            let (path, points, mut limits, _, label) = problem.unwrap();
            limits.max_acceleration = None;
            println!("{label}, without acceleration limits");
            (path, limits, points)
        }
        None => {
            // KT_VELOCITY_SCALE scales the velocity limits (1.5: the torque limits bind
            // everywhere)
            let velocity_scale: f64 =
                std::env::var("KT_VELOCITY_SCALE").ok().and_then(|v| v.parse().ok()).unwrap_or(1.0);
            (topp_problems::puma_path(), topp_problems::puma_limits(Some(velocity_scale)), 100)
        }
    };
    let torque = &limits.max_torque;
    let velocity = limits.max_velocity.clone().unwrap_or_else(|| vec![f64::INFINITY; 6]);
    let tolerance =
        std::env::var("TOPP_TOLERANCE").ok().and_then(|v| v.parse().ok()).unwrap_or(1e-9);
    let options = ToppOptions { discretization: scheme, tolerance, ..ToppOptions::default() };
    let runs = 30;
    let points: usize =
        std::env::var("KT_POINTS").ok().and_then(|v| v.parse().ok()).unwrap_or(default_points);
    let (mut t_dyn, mut t_solve) = (Vec::new(), Vec::new());
    let mut result = None;
    for _ in 0..runs {
        let start = Instant::now();
        let d = PathDynamics::compute(&robot, &path, points).unwrap();
        let mid = Instant::now();
        let sol = parameterize(&d, &limits, &options).unwrap();
        t_dyn.push((mid - start).as_secs_f64() * 1e3);
        t_solve.push(mid.elapsed().as_secs_f64() * 1e3);
        result = Some((d, sol));
    }
    let (d, sol) = result.unwrap();
    // the reachability analysis on the same problem: a reused planner and output, as a control
    // loop would hold them; more runs, since one takes microseconds
    let mut planner = ReachabilityPlanner::with_capacity(points, 6);
    let mut ra = planner.solve(&d, &limits, &options).unwrap();
    let (mut t_ra_dyn, mut t_ra) = (Vec::new(), Vec::new());
    for _ in 0..10 * runs {
        let start = Instant::now();
        let d = PathDynamics::compute(&robot, &path, points).unwrap();
        let mid = Instant::now();
        planner.plan(&d, &limits, &options, &mut ra).unwrap();
        t_ra_dyn.push((mid - start).as_secs_f64() * 1e3);
        t_ra.push(mid.elapsed().as_secs_f64() * 1e3);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let min = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
    println!(
        "ours ({scheme:?}): T = {:.9} s, clarabel iterations {}",
        sol.duration, sol.iterations
    );
    println!(
        "ours: path dynamics {:.3} ms (min {:.3}), SOCP {:.3} ms (min {:.3}), total {:.3} ms, over {runs} runs",
        mean(&t_dyn),
        min(&t_dyn),
        mean(&t_solve),
        min(&t_solve),
        mean(&t_dyn) + mean(&t_solve)
    );
    println!(
        "ours (reachability): T = {:.9} s ({:+.2e} relative to the SOCP), {} LP steps, {} uncertified steps",
        ra.duration,
        ra.duration / sol.duration - 1.0,
        planner.lp_steps(),
        planner.uncertified_steps()
    );
    println!(
        "ours: path dynamics {:.3} ms (min {:.3}), reachability {:.4} ms (min {:.4}), total {:.3} ms, over {} runs",
        mean(&t_ra_dyn),
        min(&t_ra_dyn),
        mean(&t_ra),
        min(&t_ra),
        mean(&t_ra_dyn) + mean(&t_ra),
        10 * runs
    );
    let mut f = std::io::BufWriter::new(std::fs::File::create(&out).unwrap());
    let n = 6;
    writeln!(f, "{} {} {:?}", d.grid.len(), n, scheme).unwrap();
    writeln!(f, "{}", torque.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(" ")).unwrap();
    writeln!(f, "{}", velocity.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(" "))
        .unwrap();
    writeln!(f, "{:.17e} {:.17e}", sol.duration, ra.duration).unwrap();
    for k in 0..d.grid.len() {
        let r = k * n..(k + 1) * n;
        let row: Vec<String> = std::iter::once(d.grid[k])
            .chain(d.qs[r.clone()].iter().cloned())
            .chain(d.m[r.clone()].iter().cloned())
            .chain(d.beta[r.clone()].iter().cloned())
            .chain(d.g[r].iter().cloned())
            .map(|x| format!("{x:.17e}"))
            .collect();
        writeln!(f, "{}", row.join(" ")).unwrap();
    }
}
