//! The localizer on simulated camera data: one noisy track with outliers and an occlusion, fed to
//! the Kalman filter and to the paper's low-pass filter alike.

use flotilla_estimation::{Calibration, Localizer, LocalizerConfig};
use flotilla_model::paper_rig;
use flotilla_model::{Pose2, Rect, Twist2};
use flotilla_physics::GroundTruth;
use flotilla_physics::{camera::Camera, camera::CameraNoise, camera::Occlusion};

/// A boat weaving along the pool at about 0.12 m/s, across all four cameras.
fn truth(t: f64) -> GroundTruth {
    let (x, y) = (-5.5 + 0.12 * t, 0.8 * (0.15 * t).sin());
    let (vx, vy) = (0.12, 0.8 * 0.15 * (0.15 * t).cos());
    GroundTruth {
        boat: 0,
        time_s: t,
        pose: Pose2::new(x, y, vy.atan2(vx)),
        velocity: Twist2::new(vx, vy, 0.0),
    }
}

struct Errors {
    kalman_rmse_m: f64,
    lowpass_rmse_m: f64,
    kalman_max_m: f64,
}

fn run(seconds: f64, occlusion: Occlusion, seed: u64) -> Errors {
    let rig = paper_rig(false);
    let calibration = Calibration::new(rig.iter().map(|c| (c.id, c.calibration))).unwrap();
    let mut cameras: Vec<Camera> = rig
        .iter()
        .map(|&c| Camera::new(c, CameraNoise::default(), vec![occlusion], seed).unwrap())
        .collect();
    let mut kalman = Localizer::new(calibration.clone(), LocalizerConfig::default()).unwrap();
    let mut lowpass = Localizer::new(calibration, LocalizerConfig::low_pass()).unwrap();
    let (mut k_sq, mut l_sq, mut k_max, mut n) = (0.0, 0.0, 0.0f64, 0usize);
    let steps = (seconds * 100.0) as usize;
    for step in 0..steps {
        let t = step as f64 * 0.01;
        let now = [truth(t)];
        for camera in &mut cameras {
            if let Some(frame) = camera.observe(t, &now) {
                for d in &frame.detections {
                    kalman.ingest(d).unwrap();
                    lowpass.ingest(d).unwrap();
                }
            }
        }
        // Score both at 25 Hz once both have a track.
        if step % 4 == 0 {
            if let (Some(k), Some(l)) = (kalman.pose_at(0, t), lowpass.pose_at(0, t)) {
                let err = |p: &Pose2| {
                    ((p.x - now[0].pose.x).powi(2) + (p.y - now[0].pose.y).powi(2)).sqrt()
                };
                let (ek, el) = (err(&k.estimate.pose), err(&l.estimate.pose));
                k_sq += ek * ek;
                l_sq += el * el;
                // Worst error in the open: coasting through the shadow is allowed to drift.
                if t < occlusion.start_s || t > occlusion.end_s + 0.5 {
                    k_max = k_max.max(ek);
                }

                n += 1;
            }
        }
    }
    assert!(n > 100, "too few scored samples: {n}");
    Errors {
        kalman_rmse_m: (k_sq / n as f64).sqrt(),
        lowpass_rmse_m: (l_sq / n as f64).sqrt(),
        kalman_max_m: k_max,
    }
}

#[test]
fn kalman_filter_beats_the_low_pass_filter_on_the_same_noisy_track() {
    // The boat passes x = -1 around t = 37.5 s; shadow it there for 2 s.
    let occlusion = Occlusion {
        region: Rect::centred(-1.0, 0.0, 1.0, 3.7),
        start_s: 36.0,
        end_s: 38.0,
    };
    let errors = run(80.0, occlusion, 42);
    eprintln!(
        "position RMSE: Kalman {:.4} m, low-pass {:.4} m, ratio {:.2}; Kalman worst outside the shadow {:.3} m",
        errors.kalman_rmse_m,
        errors.lowpass_rmse_m,
        errors.lowpass_rmse_m / errors.kalman_rmse_m,
        errors.kalman_max_m
    );
    assert!(errors.kalman_rmse_m < errors.lowpass_rmse_m);
    // Outliers never drag the Kalman estimate far.
    assert!(
        errors.kalman_max_m < 0.05,
        "worst Kalman error {}",
        errors.kalman_max_m
    );
}

#[test]
fn poses_are_flagged_coasting_in_an_occlusion_and_forgotten_much_later() {
    let rig = paper_rig(false);
    let calibration = Calibration::new(rig.iter().map(|c| (c.id, c.calibration))).unwrap();
    let mut camera = Camera::new(rig[0], CameraNoise::default(), vec![], 1).unwrap();
    let mut localizer = Localizer::new(calibration, LocalizerConfig::default()).unwrap();
    let still = [GroundTruth {
        boat: 4,
        time_s: 0.0,
        pose: Pose2::new(-4.5, 0.0, 0.0),
        velocity: Twist2::default(),
    }];
    for step in 0..200 {
        if let Some(frame) = camera.observe(step as f64 * 0.01, &still) {
            for d in &frame.detections {
                localizer.ingest(d).unwrap();
            }
        }
    }
    let fresh = localizer.pose_at(4, 2.0).unwrap();
    let stale = localizer.pose_at(4, 4.0).unwrap();
    assert!(!fresh.coasting && stale.coasting);
    assert!(stale.estimate.position_sigma_m > fresh.estimate.position_sigma_m);
    assert!(localizer.poses_at(20.0).is_empty());
    assert!(localizer.stats().accepted > 30);
}
