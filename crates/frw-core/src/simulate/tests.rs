//! Tests of `simulate`: the run loop against a plain RK4 that reads the road at every
//! stage.

use super::*;
use crate::effects::{BumpStop, Patch};
use crate::road::Obstacle;
use crate::travel::Speed;

/// The run of `sim` by the textbook loop: the road read afresh at every RK4 stage and at
/// every sample.
fn textbook(sim: &Simulation) -> Channels {
    let mut ch = Channels::with_capacity((sim.steps / sim.decimation + 1) as usize);
    let mut y = [0.0; STATE_LEN];
    let mut f = |t: f64, y: &State, dy: &mut State| {
        let (zr, vr) = sim.road_at(t);
        sim.model.derivatives(y, &zr, &vr, dy);
    };
    for step in 0..=sim.steps {
        let t = step as f64 * sim.dt;
        if step.is_multiple_of(sim.decimation) {
            let roads = sim.roads_at(t, &mut StageRoad::default());
            ch.push(&sim.sample_on(step, t, &y, &roads));
        }
        if step == sim.steps {
            break;
        }
        rk4_step(&mut f, t, &mut y, sim.dt);
    }
    ch
}

fn scenarios() -> Vec<Scenario> {
    let mut plain = Scenario::default();
    plain.run.duration = 2.0;
    plain.road.class = crate::road::RoadClass::E;
    // a speed profile (the stage times map to distances non-linearly), a contact patch
    // (the felt road is not the recorded one), a bump stop (the equations with effects)
    // and an obstacle
    let mut varied = plain.clone();
    varied.run.speed = Speed::Profile {
        t: vec![0.0, 1.0, 2.0],
        v: vec![4.0, 9.0, 6.0],
    };
    varied.effects.patch = Some(Patch { length: 0.2 });
    varied.effects.bump_stop = Some(BumpStop {
        compression: 0.02,
        rebound: 0.03,
        stiffness: 2e6,
    });
    varied.road.obstacles = vec![Obstacle::HalfRound {
        at: 3.0,
        height: 0.08,
        diameter: None,
    }];
    varied.run.output_rate = 1000.0;
    vec![plain, varied]
}

#[test]
fn the_run_is_the_textbook_rk4_bit_for_bit() {
    for (k, sc) in scenarios().iter().enumerate() {
        let sim = Simulation::new(sc, None).unwrap();
        if k == 1 {
            assert!(!Arc::ptr_eq(&sim.road, &sim.felt_road));
            assert!(sim.model.effects.in_equations());
        }
        let run = sim.run_collect().unwrap();
        let want = textbook(&sim);
        assert_eq!(run.columns.len(), want.columns.len());
        for (c, (a, b)) in run.columns.iter().zip(&want.columns).enumerate() {
            assert!(a == b, "scenario {k}, column {c} differs");
        }
    }
}

#[test]
fn a_run_keeping_some_columns_keeps_them_bit_for_bit_and_leaves_the_others_empty() {
    let sim = Simulation::new(&scenarios()[1], None).unwrap();
    let all = sim.run_collect().unwrap();
    let keep = ["t", "defl_3", "body_acc", "not_a_channel", "defl_3"];
    let some = sim.run_keeping(Some(&keep)).unwrap();
    assert_eq!(some.columns.len(), all.columns.len());
    for (name, (a, b)) in crate::channels::NAMES
        .iter()
        .zip(some.columns.iter().zip(&all.columns))
    {
        if keep.contains(name) {
            assert!(a == b && !a.is_empty(), "{name} differs");
        } else {
            assert!(a.is_empty(), "{name} was kept");
        }
    }
}

#[test]
fn the_stage_road_reads_again_only_at_a_new_time() {
    let sim = Simulation::new(&scenarios()[0], None).unwrap();
    let mut road = StageRoad::default();
    let a = *road.at(&sim, 0.25).0;
    assert_eq!(a, sim.road_at(0.25).0);
    // the same time gives the kept road; another time reads the road there
    assert_eq!(*road.at(&sim, 0.25).0, a);
    let later = 0.25 + 0.1;
    assert_eq!(*road.at(&sim, later).0, sim.road_at(later).0);
    assert_ne!(sim.road_at(later).0, a);
}
