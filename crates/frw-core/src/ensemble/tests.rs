//! Tests of `ensemble`: every member's run is the single run's.

use super::*;
use crate::effects::{BumpStop, Damper, Friction, Rubber, Track};
use crate::scenario::Scenario;
use crate::vehicle::Mode;

/// Six members on one road: masses, dampings, both wheel laws, both contacts, both modes.
fn members() -> Vec<Simulation> {
    let mut base = Scenario::default();
    base.run.duration = 3.0;
    base.road.class = crate::road::RoadClass::E;
    let first = Simulation::new(&base, None).unwrap();
    let road = Arc::clone(&first.road);
    let mut out = vec![first];
    for k in 1..6 {
        let mut sc = base.clone();
        sc.vehicle.hull_mass *= 1.0 + 0.1 * k as f64;
        sc.vehicle.suspension_damping.0[k % STATIONS] *= 0.5;
        if k % 2 == 1 {
            sc.wheel.law = crate::scenario::LawKind::Linear;
            sc.wheel.k = Some(6.0e5);
        }
        if k == 3 {
            sc.wheel.contact = Some(Contact::Bilateral);
        }
        if k == 4 {
            sc.mode = Mode::Paper;
        }
        out.push(Simulation::on_road(&sc, Arc::clone(&road)).unwrap());
    }
    out
}

#[test]
fn every_member_is_its_single_run_bit_for_bit() {
    let all = members();
    // six members go in one wide group, three in one narrow group
    for sims in [&all[..], &all[..3]] {
        every_member_is_alone(sims);
    }
    let sims = &all;
    let seats = vec![0.5; sims.len()];
    for (sim, s) in sims.iter().zip(summarize(sims, &seats).unwrap()) {
        let alone = sim.summarize(0.5, &mut |_: &crate::channels::Sample| {
            std::ops::ControlFlow::Continue(())
        });
        assert_eq!(s.unwrap(), alone.unwrap());
    }
}

fn every_member_is_alone(sims: &[Simulation]) {
    let together = run_collect(sims).unwrap();
    assert_eq!(together.len(), sims.len());
    for (k, (sim, ch)) in sims.iter().zip(together).enumerate() {
        let alone = sim.run_collect().unwrap();
        let ch = ch.unwrap();
        assert_eq!(ch.columns.len(), alone.columns.len());
        for (c, (a, b)) in ch.columns.iter().zip(&alone.columns).enumerate() {
            assert!(a == b, "member {k}, column {c} differs");
        }
    }
}

/// Members with each mechanism of `[effects]` inside the equations, alone and together,
/// beside members without any: stops that engage, an asymmetric damper, friction, the
/// track belt, the rubber's loss, and all five at once.
fn members_with_effects() -> Vec<Simulation> {
    let all = members();
    let road = Arc::clone(&all[0].road);
    let mut base = Scenario::default();
    base.run.duration = 3.0;
    base.road.class = crate::road::RoadClass::E;
    let stop = BumpStop {
        compression: 0.004,
        rebound: 0.003,
        stiffness: 4e5,
    };
    let with = |f: &dyn Fn(&mut crate::effects::Effects), linear: bool| {
        let mut sc = base.clone();
        f(&mut sc.effects);
        if linear {
            sc.wheel.law = crate::scenario::LawKind::Linear;
            sc.wheel.k = Some(6.0e5);
        }
        Simulation::on_road(&sc, Arc::clone(&road)).unwrap()
    };
    let friction = Friction {
        force: 900.0,
        velocity_scale: 0.02,
    };
    let mut out = vec![
        all[1].clone(),
        with(&|e| e.bump_stop = Some(stop), false),
        with(&|e| e.damper = Some(Damper { rebound_ratio: 2.5 }), true),
        with(&|e| e.friction = Some(friction), false),
        with(&|e| e.track = Some(Track { stiffness: 3e5 }), false),
        with(&|e| e.rubber = Some(Rubber { loss_time: 2e-3 }), true),
        with(
            &|e| {
                e.bump_stop = Some(stop);
                e.damper = Some(Damper { rebound_ratio: 0.6 });
                e.friction = Some(friction);
                e.track = Some(Track { stiffness: 2e5 });
                e.rubber = Some(Rubber { loss_time: 1e-3 });
            },
            false,
        ),
        all[4].clone(),
    ];
    out[0].model.params.hull_mass *= 1.05;
    out
}

#[test]
fn members_with_mechanisms_are_their_single_runs_bit_for_bit() {
    let sims = members_with_effects();
    let stops = sims[1].run_collect().unwrap();
    let defl = stops.get("defl_1").unwrap();
    assert!(
        defl.iter().any(|&d| d > 0.004) && defl.iter().any(|&d| d < -0.003),
        "the stops never engage: the test would not see their law"
    );
    // eight in one wide group; the mechanisms in a narrow group of four, and two without
    // any beside two with them
    every_member_is_alone(&sims);
    every_member_is_alone(&sims[1..5]);
    every_member_is_alone(&[
        sims[0].clone(),
        sims[3].clone(),
        sims[6].clone(),
        sims[7].clone(),
    ]);
}

#[test]
fn a_member_that_diverges_leaves_the_others_running() {
    let mut sims = members();
    // a wheel mass of a microgram: the step is far beyond its stability bound
    sims[2].model.params.wheel_mass.0[1] = 1e-9;
    let out = run_collect(&sims).unwrap();
    assert!(
        matches!(out[2], Err(Error::Diverged { .. })),
        "{:?}",
        out[2].as_ref().err()
    );
    let alone = sims[5].run_collect().unwrap();
    assert!(out[5].as_ref().unwrap().columns == alone.columns);
}

#[test]
fn members_that_cannot_share_are_refused() {
    let mut sims = members();
    let mut other = sims[1].clone();
    other.felt_road = Arc::new(other.road.averaged(0.3));
    assert!(!compatible(&sims[0], &other));
    sims.push(other);
    let e = run_collect(&sims).unwrap_err().to_string();
    assert!(e.contains("cannot share an ensemble"), "{e}");
    let mut shorter = members();
    shorter[1].steps -= 1;
    assert!(run_collect(&shorter).is_err());
}
