//! Tests of `measured`.

use super::*;
use crate::diagnose::course::course_road;

fn cols(n: usize, dt: f64) -> (Vec<String>, Vec<Vec<f64>>) {
    let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
    let road: Vec<f64> = t.iter().map(|t| 0.01 * t.sin()).collect();
    let acc: Vec<f64> = t.iter().map(|t| t.cos()).collect();
    (
        vec!["t".into(), "road_1".into(), "body_acc".into()],
        vec![t, road, acc],
    )
}

#[test]
fn a_good_run_is_read() {
    let (n, c) = cols(100, 0.005);
    let r = MeasuredRun::new("a.csv", &n, &c, Some(10.0)).unwrap();
    assert!((r.fs - 200.0).abs() < 1e-9);
    assert_eq!(r.channels.len(), 1);
    let (p, x0) = r.profile(&[1.35, 0.69, 0.02, -0.66, -1.32]).unwrap();
    assert_eq!(x0, 1.32);
    // the front station's first sample sits at x = W
    assert!((p.eval(2.67).0 - c[1][0]).abs() < 1e-12);
    assert!((p.eval(2.67 + 0.05 * 10.0).0 - c[1][10]).abs() < 1e-9);
}

#[test]
fn upsampling_keeps_samples_and_interpolates_a_band_limited_signal() {
    let n = 400;
    let f = |k: f64| (2.0 * std::f64::consts::PI * 7.0 * k / n as f64).sin() + 0.01 * k;
    let z: Vec<f64> = (0..n).map(|k| f(k as f64)).collect();
    let u = upsample(&z, 4);
    assert_eq!(u.len(), (n - 1) * 4 + 1);
    for j in 40..u.len() - 40 {
        let x = j as f64 / 4.0;
        assert!((u[j] - f(x)).abs() < 2e-2, "{j}: {} vs {}", u[j], f(x));
    }
    for k in 0..n {
        assert!((u[4 * k] - z[k]).abs() < 2e-2);
    }
}

#[test]
fn a_course_road_is_its_linear_interpolant_without_the_images() {
    // 5 and 12 cycles/m on a 2.5 cm course: the linear interpolant carries each at
    // sinc²(π·κ·Δx) of its samples', and a slope with no staircase
    use std::f64::consts::PI;
    let dx = 0.025;
    let n = 8000;
    let wave =
        |x: f64, a: f64| (2.0 * PI * 5.0 * x).sin() * a + 0.3 * (2.0 * PI * 12.0 * x + 0.4).cos();
    let z: Vec<f64> = (0..n).map(|k| wave(k as f64 * dx, 1.0)).collect();
    let p = Profile::new(0.0, dx, z).unwrap();
    let h = |kappa: f64| ((PI * kappa * dx).sin() / (PI * kappa * dx)).powi(2);
    let expect = |x: f64| {
        h(5.0) * (2.0 * PI * 5.0 * x).sin() + h(12.0) * 0.3 * (2.0 * PI * 12.0 * x + 0.4).cos()
    };
    let slope = |x: f64| {
        h(5.0) * 2.0 * PI * 5.0 * (2.0 * PI * 5.0 * x).cos()
            - h(12.0) * 0.3 * 2.0 * PI * 12.0 * (2.0 * PI * 12.0 * x + 0.4).sin()
    };
    let r = course_road(&p, 1e9, dx / 16.0, Between::Linear).unwrap();
    assert!((r.dx() - dx / 16.0).abs() < 1e-12);
    let (mut worst_z, mut worst_s) = (0.0f64, 0.0f64);
    for j in 0..20_000 {
        let x = 20.0 + j as f64 * 0.00731;
        let (zz, ss) = r.eval(x);
        worst_z = worst_z.max((zz - expect(x)).abs());
        worst_s = worst_s.max((ss - slope(x)).abs());
    }
    // a staircase of the fine spacing Δx' is off by at most Σ a·k²·Δx'/2 (2.1 here,
    // of a slope of amplitude 31)
    let bound: f64 = [(1.0, 5.0), (0.3, 12.0)]
        .iter()
        .map(|(a, kappa)| a * (2.0 * PI * kappa).powi(2) * r.dx() / 2.0)
        .sum();
    assert!(worst_z < 2e-3, "elevation off by {worst_z}");
    assert!(
        worst_s < 1.05 * bound,
        "slope off by {worst_s}, bound {bound}"
    );
    // the course's own staircase, 16 times as coarse, departs from it by far more
    let stair = (0..20_000)
        .map(|j| 20.0 + j as f64 * 0.00731)
        .map(|x| (p.eval(x).1 - slope(x)).abs())
        .fold(0.0f64, f64::max);
    assert!(stair > 10.0 * worst_s, "{stair} vs {worst_s}");
    // read band-limited, the samples' own content is kept whole
    let bl = course_road(&p, 1e9, dx / 16.0, Between::BandLimited).unwrap();
    let off = (0..20_000)
        .map(|j| 20.0 + j as f64 * 0.00731)
        .map(|x| (bl.eval(x).0 - wave(x, 1.0)).abs())
        .fold(0.0f64, f64::max);
    assert!(off < 2e-3, "{off}");
    // and above the cut nothing is left
    let cut = course_road(&p, 8.0, dx / 16.0, Between::Linear).unwrap();
    let off = (0..20_000)
        .map(|j| 20.0 + j as f64 * 0.00731)
        .map(|x| (cut.eval(x).0 - h(5.0) * (2.0 * PI * 5.0 * x).sin()).abs())
        .fold(0.0f64, f64::max);
    assert!(off < 2e-3, "{off}");
}

#[test]
fn a_course_reads_the_stretch_a_run_drives_and_keeps_it() {
    use std::f64::consts::PI;
    // 2 km at 2.5 cm: 1, 3 and 7 cycles/m
    let dx = 0.025;
    let z: Vec<f64> = (0..80_001)
        .map(|k| {
            let x = k as f64 * dx;
            (2.0 * PI * x).sin() + 0.2 * (6.0 * PI * x).cos() + 0.05 * (14.0 * PI * x).sin()
        })
        .collect();
    let p = Arc::new(Profile::new(-100.0, dx, z).unwrap());
    let course = Course::new(p.clone(), Between::Linear);
    let r = course.road(8.0, dx / 8.0, 512.3, 1105.7).unwrap();
    // 10 m either side, out to 50 m
    assert!((r.x_start() - 500.0).abs() < 1e-9, "{}", r.x_start());
    assert!((r.x_end() - 1150.0).abs() < 1e-6, "{}", r.x_end());
    // a trial start a centimetre on shares it
    let again = course.road(8.0, dx / 8.0, 512.31, 1105.71).unwrap();
    assert!(Arc::ptr_eq(&r, &again));
    // within the run's stretch it is the whole course's road, but for the ripple of
    // the stretch's mirrored ends, which falls off as 1/distance (2.4e-4 of the
    // amplitude 12 m in, by numpy; the diagnosis's warm-up covers 15 m and more)
    let whole = course_road(&p, 8.0, dx / 8.0, Between::Linear).unwrap();
    let worst = (0..50_000)
        .map(|j| 512.3 + j as f64 * 0.0118)
        .map(|x| (r.eval(x).0 - whole.eval(x).0).abs())
        .fold(0.0f64, f64::max);
    assert!(worst < 5e-4, "{worst}");
    // and a stretch past the course's ends is kept within it
    let end = course.road(8.0, dx / 8.0, 1880.0, 1899.0).unwrap();
    assert!((end.x_end() - p.x_end()).abs() < 1e-6);
}

#[test]
fn resampling_keeps_a_band_limited_signal() {
    // 7.3 Hz and 31 Hz at 500 Hz, to 200 Hz: both below the 90 Hz cut-off
    let f = |t: f64| {
        (2.0 * std::f64::consts::PI * 7.3 * t).sin()
            + 0.5 * (2.0 * std::f64::consts::PI * 31.0 * t + 0.4).cos()
    };
    let x: Vec<f64> = (0..5000).map(|k| f(k as f64 / 500.0)).collect();
    let y = resample(&x, 2000, 0.45 * 200.0 / 500.0);
    assert_eq!(y.len(), 2000);
    for (k, v) in y.iter().enumerate().skip(100).take(1800) {
        let want = f(k as f64 / 200.0);
        assert!((v - want).abs() < 5e-3, "{k}: {v} vs {want}");
    }
    // content above the cut-off is removed: 120 Hz is gone
    let z: Vec<f64> = (0..5000)
        .map(|k| (2.0 * std::f64::consts::PI * 120.0 * k as f64 / 500.0).sin())
        .collect();
    let r = resample(&z, 2000, 0.45 * 200.0 / 500.0);
    assert!(frw_core::spectra::rms(&r[100..1900]) < 1e-3);
}

#[test]
fn bad_runs_are_refused_with_the_place() {
    let (mut n, mut c) = cols(100, 0.005);
    c[2][40] = f64::NAN;
    let e = MeasuredRun::new("a.csv", &n, &c, Some(10.0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("body_acc") && e.contains("row 41"), "{e}");
    c[2][40] = 0.0;
    c[0][50] = c[0][49];
    let e = MeasuredRun::new("a.csv", &n, &c, Some(10.0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("row 51"), "{e}");
    c[0][50] = 50.0 * 0.005 + 0.002;
    let e = MeasuredRun::new("a.csv", &n, &c, Some(10.0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("irregular"), "{e}");
    let (_, c) = cols(100, 0.005);
    n[2] = "body_ac".into();
    let e = MeasuredRun::new("a.csv", &n, &c, Some(10.0))
        .unwrap_err()
        .to_string();
    assert!(e.contains("did you mean `body_acc`"), "{e}");
    n[2] = "body_acc".into();
    n[1] = "pitch".into();
    // no road column: the road is unknown, for the diagnosis to estimate
    let r = MeasuredRun::new("a.csv", &n, &c, Some(10.0)).unwrap();
    assert!(matches!(r.road, RoadInput::Unknown), "{:?}", r.road);
    n[1] = "road_1".into();
    let e = MeasuredRun::new("a.csv", &n, &c, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("speed"), "{e}");
}
