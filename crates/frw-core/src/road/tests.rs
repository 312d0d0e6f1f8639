//! Tests of `road`.

use super::*;

#[test]
fn patch_average_attenuates_a_sinusoid_by_its_sinc() {
    let (dx, n, len) = (0.01, 1.3, 0.3);
    let z: Vec<f64> = (0..4000)
        .map(|k| (2.0 * PI * n * k as f64 * dx).sin())
        .collect();
    let p = Profile::new(0.0, dx, z).unwrap();
    let a = p.averaged(len);
    let expect = (PI * n * len).sin() / (PI * n * len);
    // interior samples only (the ends are held constant)
    let amp = a.z()[500..3500].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!((amp - expect).abs() < 2e-3, "{amp} vs {expect}");
    assert_eq!(p.averaged(0.0), p);
}

#[test]
fn a_coarse_road_is_averaged_as_finely_as_a_fine_one() {
    // a 0.1 m road under a 0.34 m patch: the average and its slope, read between the
    // averaged road's samples, must be the average's, wherever they are read
    let (dx, len) = (0.1, 0.34);
    let p = RoadSpec::class(RoadClass::E, Method::Fwn, 3, dx)
        .synthesize(200.0)
        .unwrap();
    let a = p.averaged(len);
    let (mut e2, mut s2, mut r2, mut q2) = (0.0, 0.0, 0.0, 0.0);
    for k in 0..4000 {
        let x = 20.0 + k as f64 * 0.0397;
        // the exact average of the linear interpolant (midpoint rule at 0.1 mm), and its
        // slope (z(x + L/2) − z(x − L/2))/L
        let m = 3400;
        let exact = (0..m)
            .map(|j| p.eval(x - 0.5 * len + (j as f64 + 0.5) * len / m as f64).0)
            .sum::<f64>()
            / m as f64;
        let rate = (p.eval(x + 0.5 * len).0 - p.eval(x - 0.5 * len).0) / len;
        let (z, s) = a.eval(x);
        e2 += (z - exact).powi(2);
        s2 += exact * exact;
        r2 += (s - rate).powi(2);
        q2 += rate * rate;
    }
    let (rel, rel_rate) = ((e2 / s2).sqrt(), (r2 / q2).sqrt());
    assert!(
        rel < 1e-4,
        "the averaged road is {rel:.2e} (RMS) from the average"
    );
    // (sampled at the road's own knots: 3.5·10⁻³ and 0.20)
    assert!(
        rel_rate < 2e-2,
        "its slope is {rel_rate:.2e} (RMS) from the average's"
    );
}

#[test]
fn class_values_follow_table_4() {
    let v: Vec<f64> = RoadClass::ALL.iter().map(|c| c.gd_n0() * 1e6).collect();
    assert_eq!(
        v,
        [
            16.0, 64.0, 256.0, 1024.0, 4096.0, 16384.0, 65536.0, 262144.0
        ]
    );
    assert_eq!(RoadClass::parse("d").unwrap(), RoadClass::D);
    assert!(RoadClass::parse("Z").is_err());
}

#[test]
fn ou_variance_matches_its_spectrum() {
    // ∫0^∞ Gd n0²/(n_c²+n²) dn = Gd n0² π/(2 n_c)
    let (_, var) = ou_coefficients(1024e-6, 0.011, 0.025);
    let expect = 1024e-6 * N0 * N0 * PI / (2.0 * 0.011);
    assert!((var / expect - 1.0).abs() < 1e-12);
}

#[test]
fn profile_interpolates_linearly() {
    let p = Profile::new(1.0, 0.5, vec![0.0, 1.0, 3.0]).unwrap();
    assert_eq!(p.eval(1.25), (0.5, 2.0));
    assert_eq!(p.eval(1.75), (2.0, 4.0));
    assert_eq!(p.eval(0.0), (0.0, 0.0));
    assert_eq!(p.eval(9.0), (3.0, 0.0));
    assert_eq!(p.x_end(), 2.0);
}

#[test]
fn measured_profile_must_be_uniform() {
    assert!(Profile::from_samples(&[0.0, 0.1, 0.2], &[0.0, 0.0, 0.0]).is_ok());
    let e = Profile::from_samples(&[0.0, 0.1, 0.25], &[0.0; 3])
        .unwrap_err()
        .to_string();
    assert!(e.contains("row 3"), "{e}");
    assert!(Profile::from_samples(&[0.0, 0.1, 0.1], &[0.0; 3]).is_err());
}

#[test]
fn same_seed_same_road_other_seed_other_road() {
    let s = RoadSpec::class(RoadClass::D, Method::Fwn, 7, 0.025);
    let a = s.synthesize(100.0).unwrap();
    assert_eq!(a, s.synthesize(100.0).unwrap());
    let b = RoadSpec { seed: 8, ..s }.synthesize(100.0).unwrap();
    assert_ne!(a.z(), b.z());
}

#[test]
fn obstacles_have_their_shapes() {
    // a 0.1 m half-round: a semicircle of radius 0.1 m, 0.2 m long
    let h = Obstacle::HalfRound {
        at: 5.0,
        height: 0.1,
        diameter: None,
    };
    assert!((h.length() - 0.2).abs() < 1e-12);
    assert!((h.elevation(5.1) - 0.1).abs() < 1e-12);
    assert!((h.elevation(5.1 + 0.06) - (0.01f64 - 0.0036).sqrt()).abs() < 1e-12);
    assert_eq!(h.elevation(4.99), 0.0);
    assert_eq!(h.elevation(5.21), 0.0);
    // a flatter segment: 0.05 m high on a 1 m circle
    let f = Obstacle::HalfRound {
        at: 0.0,
        height: 0.05,
        diameter: Some(1.0),
    };
    assert!((f.length() - 2.0 * (0.25f64 - 0.45f64.powi(2)).sqrt()).abs() < 1e-12);
    assert!((f.elevation(f.length() / 2.0) - 0.05).abs() < 1e-12);
    let t = Obstacle::Trapezoid {
        at: 1.0,
        height: 0.2,
        ramp: 0.5,
        length: 1.0,
    };
    assert!((t.elevation(1.25) - 0.1).abs() < 1e-12 && t.elevation(2.0) == 0.2);
    assert!((t.elevation(2.75) - 0.1).abs() < 1e-12 && t.elevation(3.1) == 0.0);
    let st = Obstacle::Step {
        at: 2.0,
        height: -0.05,
    };
    assert_eq!(
        (st.elevation(1.9), st.elevation(2.0), st.elevation(50.0)),
        (0.0, -0.05, -0.05)
    );
    let p = Obstacle::Pothole {
        at: 3.0,
        depth: 0.08,
        length: 0.4,
    };
    assert_eq!(
        (p.elevation(2.9), p.elevation(3.2), p.elevation(3.5)),
        (0.0, -0.08, 0.0)
    );
    // added to a profile, counted from the origin
    let mut prof = Profile::new(-3.0, 0.01, vec![0.01; 1000]).unwrap();
    prof.add_obstacles(&[h], -2.0);
    assert!((prof.eval(3.1).0 - 0.11).abs() < 1e-9);
    assert!((prof.eval(0.0).0 - 0.01).abs() < 1e-12);
}

#[test]
fn bad_obstacles_are_refused_with_their_key() {
    let e = Obstacle::HalfRound {
        at: 1.0,
        height: 0.2,
        diameter: Some(0.1),
    }
    .validate(2)
    .unwrap_err()
    .to_string();
    assert!(e.contains("road.obstacles[2].diameter"), "{e}");
    let e = Obstacle::Pothole {
        at: -1.0,
        depth: 0.1,
        length: 0.3,
    }
    .validate(0)
    .unwrap_err()
    .to_string();
    assert!(e.contains("road.obstacles[0].at"), "{e}");
}

/// `eval`'s slope is its segment's (z[k+1] − z[k])/dx, to the bit, also after the samples
/// change (fade-in, obstacles, averaging).
fn slopes_match_the_samples(p: &Profile) {
    let z = p.z();
    for k in 0..z.len() - 1 {
        let x = p.x_start() + (k as f64 + 0.5) * p.dx();
        let want = (z[k + 1] - z[k]) / p.dx();
        assert!(
            p.eval(x).1 == want,
            "segment {k}: {} vs {want}",
            p.eval(x).1
        );
    }
}

#[test]
fn kept_slopes_follow_the_samples() {
    let mut p = RoadSpec::class(RoadClass::D, Method::Fwn, 7, 0.025)
        .synthesize(60.0)
        .unwrap();
    slopes_match_the_samples(&p);
    p.fade_in(5.0, 10.0);
    slopes_match_the_samples(&p);
    let bump = Obstacle::HalfRound {
        at: 20.0,
        height: 0.1,
        diameter: None,
    };
    p.add_obstacles(&[bump], p.x_start());
    slopes_match_the_samples(&p);
    slopes_match_the_samples(&p.averaged(0.3));
}

#[test]
fn a_course_resampled_finer_than_it_can_hold_is_refused() {
    // a distance column in mm read as m: 1 km of course at a 1 µm median spacing
    let x = [0.0, 1e-6, 2e-6, 1e3];
    let e = Profile::through(&x, &[0.0; 4], 1e-6).unwrap_err();
    assert!(e.to_string().contains("coarser spacing"), "{e}");
    assert!(Profile::through(&x, &[0.0; 4], 0.1).is_ok());
}
