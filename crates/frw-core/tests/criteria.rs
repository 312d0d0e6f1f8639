//! The military ride criteria on whole runs: absorbed power on random roads, and the
//! shock criterion over discrete obstacles on the shock test course (a flat road).

use frw_core::channels::Channels;
use frw_core::road::{Obstacle, RoadClass};
use frw_core::scenario::Scenario;
use frw_core::simulate::Simulation;
use frw_core::wheel::Contact;

/// The shock course: a flat road, one half-round `height` m high 20 m ahead, at `speed`.
fn shock_course(height: f64, speed: f64) -> Scenario {
    let mut sc = Scenario::default();
    sc.road.flat = true;
    sc.road.dx = 0.005;
    sc.road.obstacles = vec![Obstacle::HalfRound {
        at: 20.0,
        height,
        diameter: None,
    }];
    sc.run.speed = speed.into();
    sc.run.duration = (20.0 + 2.0 * height + 2.67) / speed + 3.0;
    sc.run.dt = 0.0005;
    sc.run.output_rate = 1000.0;
    sc
}

fn peak(sc: &Scenario) -> f64 {
    let sim = Simulation::new(sc, None).unwrap();
    let s = sim
        .summarize(sc.comfort.seat_x, &mut Channels::default())
        .unwrap();
    assert_eq!(s.shock.len(), 1, "{:?}", s.shock);
    let row = &s.shock[0];
    assert_eq!(row.shape, "half_round");
    assert!(
        row.t_peak >= row.window[0] && row.t_peak <= row.window[1],
        "{row:?}"
    );
    row.peak_g
}

#[test]
fn the_shock_peak_grows_with_the_obstacle_and_the_speed() {
    let (low, high) = (
        peak(&shock_course(0.10, 5.0)),
        peak(&shock_course(0.25, 5.0)),
    );
    assert!(high > 1.5 * low && low > 0.05, "{low} g, {high} g");
    let fast = peak(&shock_course(0.10, 10.0));
    assert!(fast > low, "{low} g at 5 m/s, {fast} g at 10 m/s");
}

#[test]
fn a_tall_obstacle_throws_the_wheel_off_the_track_and_a_contact_patch_envelopes_it() {
    let mut sc = shock_course(0.3, 8.0);
    assert_eq!(sc.contact(), Contact::Unilateral);
    let ch = Simulation::new(&sc, None).unwrap().run_collect().unwrap();
    let airborne = ch
        .get("contact_1")
        .unwrap()
        .iter()
        .filter(|c| **c == 0.0)
        .count();
    assert!(airborne > 0, "the front wheel never left the track");
    let bare = peak(&sc);
    sc.effects.patch = Some(frw_core::effects::Patch { length: 0.5 });
    let enveloped = peak(&sc);
    assert!(
        enveloped < bare,
        "patch {enveloped} g, point contact {bare} g"
    );
}

#[test]
fn absorbed_power_rises_with_roughness_and_speed() {
    let power = |class: RoadClass, speed: f64| {
        let mut sc = Scenario::default();
        sc.road.class = class;
        sc.run.speed = speed.into();
        sc.run.duration = 40.0;
        let sim = Simulation::new(&sc, None).unwrap();
        let s = sim
            .summarize(sc.comfort.seat_x, &mut Channels::default())
            .unwrap();
        assert!(s.shock.is_empty());
        s.seat.absorbed_power
    };
    let (c, d) = (power(RoadClass::C, 8.0), power(RoadClass::D, 8.0));
    // four times the roughness PSD: four times the power, for a linear-enough vehicle
    assert!(d / c > 3.0 && d / c < 5.0, "{c} W on C, {d} W on D");
    assert!(power(RoadClass::D, 12.0) > d);
}

#[test]
fn obstacles_need_a_rate_the_shock_filters_can_use() {
    let mut sc = shock_course(0.1, 5.0);
    sc.run.output_rate = 200.0;
    let e = sc.validate().unwrap_err().to_string();
    assert!(e.contains("run.output_rate") && e.contains("500 Hz"), "{e}");
}

#[test]
fn a_flat_road_too_fine_to_hold_is_refused_not_allocated() {
    // 20 m/s for 3 h at 1 mm: 2.2e8 samples
    let mut sc = shock_course(0.1, 20.0);
    sc.road.dx = 0.001;
    sc.run.duration = 11_000.0;
    let Err(e) = Simulation::new(&sc, None) else {
        panic!("a 2.2e8-sample road was accepted")
    };
    let e = e.to_string();
    assert!(
        e.contains("exceed the limit") && e.contains("road.dx"),
        "{e}"
    );
}
