//! Vision then force: IBVS on rendered images brings the probe above an
//! AprilTag plate, then a guarded approach and parallel hybrid control press 10 N and slide.

use kinesight_pipeline::scenario::{
    PRESS_PLATE, PressOutcome, PressPhase, PressReport, PressScenario,
};
use kinesight_stage::StopReason;

/// The shipped scenario with text replacements (each must apply).
fn run_with(replacements: &[(&str, &str)]) -> PressReport {
    let mut text = PRESS_PLATE.to_string();
    for (from, to) in replacements {
        assert!(text.contains(from), "{from}");
        text = text.replace(from, to);
    }
    let scenario = PressScenario::from_toml_str(&text, "test").unwrap_or_else(|e| panic!("{e}"));
    let r = scenario.run().unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "{replacements:?}: vision {} frames ({:?}, {:.3} px) until {:.3} s, gap {:.5} m \
         (designed {:.4}), min clearance {:.5} m; {:?}: contact at {:.4} s, peak at the \
         switch {:.3} N, slide {:.3}..{:.3} N (worst |F - 10| {:.3} N), slid {:.5} m",
        r.vision.iterations,
        r.vision.stop,
        r.vision.final_image_error_px,
        r.vision_end,
        r.gap_at_switch,
        r.designed_gap,
        r.min_clearance_during_vision,
        r.outcome,
        r.contact_at.unwrap_or(f64::NAN),
        r.peak_force_at_switch,
        r.slide_force_range.0,
        r.slide_force_range.1,
        r.slide_force_error,
        r.slid,
    );
    r
}

/// The test: the vision-then-force scenario converges and holds 10 N +- 0.5 N while
/// sliding 5 cm, and the peak force at the switch stays under the stated bound of 15 N.
#[test]
fn vision_then_force_converges_and_holds_10_n_while_sliding() {
    let r = run_with(&[]);
    assert_eq!(r.outcome, PressOutcome::Completed);
    // Vision: converged on the detector's corners, the tip where the desired pose puts it
    // (5 mm above the plate, to the depth accuracy of a 0.1 px corner error), and the approach
    // never touched the plate.
    assert_eq!(r.vision.stop, StopReason::Converged);
    assert!(r.vision.final_image_error_px < 0.1);
    assert!((r.designed_gap - 0.005).abs() < 1e-12, "{}", r.designed_gap);
    assert!((r.gap_at_switch - r.designed_gap).abs() < 5e-4, "gap {}", r.gap_at_switch);
    assert!(r.min_clearance_during_vision > 0.0);
    // Guarded approach at 5 mm/s: contact after gap / speed, plus the few milliseconds the
    // 1 N threshold and the sensor's 1 ms filter take.
    let contact = r.contact_at.expect("contact");
    let expected = r.vision_end + r.gap_at_switch / 0.005;
    assert!(contact > expected && contact < expected + 0.02, "contact {contact} vs {expected}");
    assert!(r.peak_force_at_switch <= 15.0, "peak {}", r.peak_force_at_switch);
    assert!(r.peak_force_at_switch >= 10.0 - 0.5, "the set point is reached before the slide");
    // The slide: 10 +- 0.5 N (true normal force at every control period), 5 cm.
    let (lo, hi) = r.slide_force_range;
    assert!(lo >= 9.5 && hi <= 10.5, "force during the slide {lo}..{hi}");
    assert!((r.slid - 0.05).abs() < 1e-3, "slid {}", r.slid);
    // The records: phases in order, one per control period after the vision, the force error
    // the set point minus the sensed force.
    let order = |p: PressPhase| p as usize;
    for w in r.records.windows(2) {
        assert!(order(w[0].phase) <= order(w[1].phase));
        assert!(w[1].time > w[0].time);
        if w[0].phase != PressPhase::Vision {
            assert!((w[1].time - w[0].time - 1e-3).abs() < 1e-9);
        }
    }
    for phase in [PressPhase::Guarded, PressPhase::Press, PressPhase::Slide, PressPhase::Hold] {
        assert!(r.records.iter().any(|x| x.phase == phase), "{phase:?} recorded");
    }
    let vision_frames = r.records.iter().filter(|x| x.phase == PressPhase::Vision).count();
    assert_eq!(vision_frames, r.vision.iterations);
    for x in r.records.iter().filter(|x| x.force_error.is_some()) {
        let e = x.force_reference.unwrap() - x.force_error.unwrap();
        // the error of the law's call, on the sensed force of the period before
        assert!(e.is_finite() && (e - 10.0).abs() < 10.0);
    }
    let hold: Vec<_> = r.records.iter().filter(|x| x.phase == PressPhase::Hold).collect();
    let last = hold.last().unwrap();
    assert!((last.normal_force - 10.0).abs() < 0.1, "held {}", last.normal_force);
    // In contact the tip sits k_e^-1 F = 0.2 mm inside the plate (the spring model).
    assert!((last.clearance + 10.0 / 5e4).abs() < 2e-5, "clearance {}", last.clearance);
}

/// Why the guarded approach: the faster the tip reaches the plate, the more momentum the force
/// loop must absorb at the switch; at 0.1 m/s the peak breaks the 15 N bound that the 5 mm/s
/// (and 2 cm/s) approach keeps.
#[test]
fn a_fast_approach_breaks_the_force_bound() {
    let slow = run_with(&[("approach_speed = 0.005", "approach_speed = 0.02")]);
    let fast = run_with(&[
        ("approach_speed = 0.005", "approach_speed = 0.1"),
        ("max_guarded_travel = 0.02", "max_guarded_travel = 0.05"),
    ]);
    assert_eq!(fast.outcome, PressOutcome::Completed);
    let excess = |r: &PressReport| r.peak_force_at_switch - 10.0;
    assert!(excess(&fast) > 3.0 * excess(&slow).max(0.0), "{} vs {}", excess(&fast), excess(&slow));
    assert!(fast.peak_force_at_switch > 15.0, "{}", fast.peak_force_at_switch);
}

/// Why the friction compensation: without `J^T S F` the plate's friction reaches the normal
/// axis through M_x^-1 (the disturbance f_per of section B.10) and the force leaves the band.
#[test]
fn friction_compensation_keeps_the_force_in_the_band() {
    let without = run_with(&[("ki = 1e5", "ki = 1e5\ncompensate_friction = false")]);
    assert_eq!(without.outcome, PressOutcome::Completed);
    assert!(without.slide_force_error > 0.5, "{}", without.slide_force_error);
}

/// Lock step: the same scenario gives the same records.
#[test]
fn press_runs_are_identical() {
    let fast = [("slide_time = 3.0", "slide_time = 0.5")];
    let a = serde_json::to_string(&run_with(&fast)).unwrap();
    let b = serde_json::to_string(&run_with(&fast)).unwrap();
    assert_eq!(a, b);
}

fn spec_error(from: &str, to: &str) -> String {
    assert!(PRESS_PLATE.contains(from), "{from}");
    match PressScenario::from_toml_str(&PRESS_PLATE.replace(from, to), "test.toml") {
        Ok(_) => panic!("accepted {to}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_fields_are_named() {
    let e = spec_error("approach_speed = 0.005", "approach_speed = -1.0");
    assert!(e.contains("test.toml") && e.contains("force.approach_speed"), "{e}");
    let e = spec_error("ramp_time = 0.3", "ramp_tme = 0.3");
    assert!(e.contains("ramp_tme"), "{e}");
    let e = spec_error("feature_error_px = 0.1", "feature_error_px = 0.0");
    assert!(e.contains("approach.stop.feature_error_px"), "{e}");
    // a desired pose 1 cm closer puts the tip 5 mm into the plate
    let e = spec_error(
        "desired = { translation = [0.0, 0.0, 0.205]",
        "desired = { translation = [0.0, 0.0, 0.195]",
    );
    assert!(e.contains("approach.servo.desired") && e.contains("0.0050 m into"), "{e}");
    let e = spec_error("control_period = 1e-3", "control_period = 1.5e-4");
    assert!(e.contains("force.control_period"), "{e}");
    let e = spec_error("contact_threshold = 1.0", "contact_threshold = 12.0");
    assert!(e.contains("force.contact_threshold"), "{e}");
}
