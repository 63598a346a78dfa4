//! Timings of the servo hot paths: one control iteration of a 4-point IBVS task (features from
//! the measurements, L, pseudo-inverse, law; budget 3 us) and the moments up to order 3 of a
//! 100-vertex polygon (budget 5 us).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use kinesight_servo::feature::{ImageMoments, ImagePoint, polygon_moments_order3};
use kinesight_servo::linalg::PseudoInverse;
use kinesight_servo::{
    ControlMode, FeatureId, FreeFlyingCamera, Gain, InteractionChoice, Selection, ServoTask, laws,
};
use kinesight_spatial::{Pose, Twist, pose_from_translation_theta_u};
use nalgebra::{DMatrix, Vector3};

fn ibvs_task(choice: InteractionChoice) -> ServoTask {
    let mut task = ServoTask::new(ControlMode::EyeInHandCamera);
    task.set_interaction(choice);
    task.set_gain(Gain::adaptive(4.0, 0.4, 30.0).unwrap());
    let a = 0.1333333333333333;
    for (x, y) in [(-a, -a), (a, -a), (a, a), (-a, a)] {
        let d = ImagePoint::new(x, y, 0.75).unwrap();
        task.add_feature(d, d, Selection::ALL).unwrap();
    }
    task
}

/// The measurements along the ViSP tutorial trajectory (V1, 200 iterations), visited back and
/// forth so that consecutive iterations see consecutive measurements, as in a real loop.
fn trajectory() -> Vec<[(f64, f64, f64); 4]> {
    let w_m_o = pose_from_translation_theta_u(
        Vector3::new(0.15, -0.1, 1.0),
        Vector3::new(10f64.to_radians(), -10f64.to_radians(), 50f64.to_radians()),
    );
    let pts =
        [(-0.1, -0.1), (0.1, -0.1), (0.1, 0.1), (-0.1, 0.1)].map(|(x, y)| Vector3::new(x, y, 0.0));
    let mut task = ibvs_task(InteractionChoice::Current);
    task.set_gain(Gain::constant(0.5).unwrap());
    let mut cam = FreeFlyingCamera::new(Pose::identity());
    let mut out = Vec::new();
    for _ in 0..200 {
        let c_m_o = cam.world_from_camera.inverse() * w_m_o;
        let m = pts.map(|p| {
            let f = ImagePoint::from_model(&c_m_o, &p).unwrap();
            (f.x, f.y, f.z)
        });
        for (i, &(x, y, z)) in m.iter().enumerate() {
            task.set_current(FeatureId(i), ImagePoint::new(x, y, z).unwrap()).unwrap();
        }
        let v = task.compute_control_law().unwrap();
        cam.apply(&Twist::from_column_slice(v.as_slice())).unwrap();
        out.push(m);
    }
    let back: Vec<_> = out.iter().rev().skip(1).copied().collect();
    out.extend(back);
    out
}

fn bench(c: &mut Criterion) {
    let traj = trajectory();
    for (name, choice, warm) in [
        ("current L", InteractionChoice::Current, true),
        ("current L, cold-start SVD", InteractionChoice::Current, false),
        ("desired L", InteractionChoice::Desired, true),
        ("mean L", InteractionChoice::Mean, true),
    ] {
        let mut task = ibvs_task(choice);
        task.set_warm_start(warm);
        task.compute_control_law().unwrap();
        let mut k = 0;
        c.bench_function(&format!("ibvs 4 points iteration ({name})"), |b| {
            b.iter(|| {
                let m = &traj[k % traj.len()];
                k += 1;
                for (i, &(x, y, z)) in black_box(m).iter().enumerate() {
                    task.set_current(FeatureId(i), ImagePoint::new(x, y, z).unwrap()).unwrap();
                }
                black_box(task.compute_control_law().unwrap()[5])
            })
        });
    }
    // the current interaction matrices along the trajectory
    let ls: Vec<DMatrix<f64>> = {
        let mut task = ibvs_task(InteractionChoice::Current);
        traj.iter()
            .map(|m| {
                for (i, &(x, y, z)) in m.iter().enumerate() {
                    task.set_current(FeatureId(i), ImagePoint::new(x, y, z).unwrap()).unwrap();
                }
                task.compute_control_law().unwrap();
                task.interaction_matrix().clone()
            })
            .collect()
    };
    for (name, warm) in [("cold start", false), ("warm start along the trajectory", true)] {
        let mut pinv = PseudoInverse::new(8, 6);
        pinv.set_warm_start(warm);
        let mut k = 0;
        c.bench_function(&format!("pseudo-inverse 8x6 (one-sided Jacobi, {name})"), |b| {
            b.iter(|| {
                k += 1;
                pinv.compute(black_box(&ls[k % ls.len()]), 1e-6).unwrap()
            })
        });
    }
    let mut k = 0;
    c.bench_function("nalgebra pseudo_inverse 8x6 (reference, allocates)", |b| {
        b.iter(|| {
            k += 1;
            black_box(ls[k % ls.len()].clone()).pseudo_inverse(1e-12).unwrap()
        })
    });

    let poly: Vec<(f64, f64)> = (0..100)
        .map(|k| {
            let t = 2.0 * std::f64::consts::PI * k as f64 / 100.0;
            let r = 0.1 + 0.02 * (5.0 * t).sin();
            (0.05 + r * t.cos(), -0.03 + 0.8 * r * t.sin())
        })
        .collect();
    c.bench_function("polygon moments order <= 3, 100 vertices", |b| {
        b.iter(|| polygon_moments_order3(black_box(&poly).iter().copied()).unwrap())
    });
    c.bench_function("polygon raw + centred moments order <= 3, 100 vertices", |b| {
        b.iter(|| ImageMoments::from_polygon(black_box(&poly), 3).unwrap())
    });
    c.bench_function("polygon raw + centred moments order <= 5, 100 vertices", |b| {
        b.iter(|| ImageMoments::from_polygon(black_box(&poly), 5).unwrap())
    });

    let c_m_o = pose_from_translation_theta_u(
        Vector3::new(0.15, -0.1, 1.0),
        Vector3::new(0.17, -0.17, 0.87),
    );
    let d = pose_from_translation_theta_u(Vector3::new(0.0, 0.0, 0.75), Vector3::zeros());
    c.bench_function("closed-form PBVS [6.71]", |b| {
        b.iter(|| laws::pbvs_desired_from_camera(black_box(&(d * c_m_o.inverse())), 0.5).unwrap())
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
