//! Tests of the next-test planner on evidence built by hand: recalibration alone against
//! a bump stop with little travel, which a smooth slow road cannot tell apart and a
//! rough fast one can.

use super::*;
use crate::diagnose::candidates::recal_params;
use crate::diagnose::report::ParamRow;
use frw_core::wheel::Contact;

fn nominal() -> Scenario {
    let mut s = Scenario::default();
    s.wheel.contact = Some(Contact::Bilateral);
    s
}

fn row(name: &str, extra: &[(&str, f64)]) -> CandidateRow {
    let mut params: Vec<ParamRow> = recal_params(&nominal())
        .iter()
        .map(|p| ParamRow {
            key: p.key.to_string(),
            unit: p.unit.to_string(),
            value: 1.0,
            sigma: 1e-3,
            interval: [0.998, 1.002],
            identified: true,
            at_bound: false,
        })
        .collect();
    params.extend(extra.iter().map(|&(key, v)| ParamRow {
        key: key.to_string(),
        unit: String::new(),
        value: v,
        sigma: 0.01 * v,
        interval: [0.98 * v, 1.02 * v],
        identified: true,
        at_bound: false,
    }));
    CandidateRow {
        name: name.into(),
        extra_params: extra.len(),
        fit_cost: 0.01,
        holdout_cost: 0.01,
        score: 0.01,
        gain: 0.0,
        params,
        simulations: 0,
    }
}

fn evidence(top: f64) -> Evidence {
    Evidence {
        candidates: vec![
            row("recalibration", &[]),
            row(
                "bump_stop",
                &[("compression", 0.03), ("rebound", 0.04), ("stiffness", 4e5)],
            ),
        ],
        weights: vec![
            Weight {
                hypothesis: "none".into(),
                weight: top,
            },
            Weight {
                hypothesis: "bump_stop".into(),
                weight: 1.0 - top,
            },
        ],
        channels: ["body_acc", "defl_1", "wheel_acc_1"]
            .iter()
            .map(|c| ChannelFloor {
                channel: c.to_string(),
                floor: 0.01,
            })
            .collect(),
    }
}

#[test]
fn a_rough_fast_road_separates_a_bump_stop_that_a_smooth_slow_one_cannot_show() {
    let plan = Plan {
        classes: vec![RoadClass::B, RoadClass::E],
        speeds: vec![5.0, 20.0],
        duration: 24.0,
        rehearse: 0,
        ..Plan::default()
    };
    let nt = next_test(&nominal(), &evidence(0.6), &plan).unwrap();
    assert!(nt.ranking.iter().all(|r| r.rehearsal.is_none()));
    assert_eq!(nt.hypotheses, ["none", "bump_stop"]);
    assert!(nt.needed, "a top weight of 0.6 leaves the question open");
    assert_eq!(nt.ranking.len(), 4);
    let best = &nt.ranking[0];
    assert_eq!(
        (best.class, best.speed),
        (RoadClass::E, 20.0),
        "{:?}",
        nt.ranking
    );
    // on the smooth road the stop is never reached: the hypotheses agree to the noise
    for r in &nt.ranking[2..] {
        assert_eq!(r.class, RoadClass::B, "{:?}", nt.ranking);
        assert!(r.separation < 1e-3 * best.separation, "{:?}", nt.ranking);
    }
    // the ready twin drives the best condition under the leading hypothesis
    assert_eq!(nt.scenario.road.class, RoadClass::E);
    assert_eq!(nt.scenario.run.duration, 24.0);
    // a decisive first answer with every value fixed needs no test
    let sure = next_test(&nominal(), &evidence(0.95), &plan).unwrap();
    assert!(!sure.needed);
}

#[test]
fn a_rehearsal_settles_where_the_stop_is_reached_and_not_where_it_never_is() {
    // one condition each: the twin of a stop on a smooth slow road is a twin of none
    let at = |class, speed| Plan {
        classes: vec![class],
        speeds: vec![speed],
        duration: 24.0,
        rehearse: 1,
        ..Plan::default()
    };
    let smooth = next_test(&nominal(), &evidence(0.6), &at(RoadClass::B, 5.0)).unwrap();
    let r = smooth.ranking[0].rehearsal.as_ref().expect("rehearsed");
    assert!(!r.settled, "{r:?}");
    // the stop, the hypothesis with an effect, is rehearsed first; its twin comes back
    // none, and the rehearsal ends there: the condition cannot settle
    assert_eq!(r.said.len(), 1, "{r:?}");
    assert_eq!(r.said[0].hypothesis, "bump_stop", "{r:?}");
    assert_eq!(r.said[0].diagnosed, "none", "{r:?}");
    let rough = next_test(&nominal(), &evidence(0.6), &at(RoadClass::E, 20.0)).unwrap();
    let r = rough.ranking[0].rehearsal.as_ref().expect("rehearsed");
    assert!(r.settled, "{r:?}");
    let said: Vec<(&str, &str)> = r
        .said
        .iter()
        .map(|s| (s.hypothesis.as_str(), s.diagnosed.as_str()))
        .collect();
    assert_eq!(
        said,
        [("bump_stop", "bump_stop"), ("none", "none")],
        "{r:?}"
    );
    // the count of simulations carries the rehearsal's diagnoses beside the ranking's
    let rehearsed: usize = r.said.iter().map(|s| s.simulations).sum();
    assert!(r.said.iter().all(|s| s.simulations > 0), "{r:?}");
    assert!(
        rough.simulations > rehearsed,
        "{} {rehearsed}",
        rough.simulations
    );
}

#[test]
fn a_rehearsal_recovers_its_hypothesis_by_its_effects_and_weight() {
    let said = |h: &str, d: &str, w: f64| Rehearsed {
        hypothesis: h.into(),
        diagnosed: d.into(),
        weight: w,
        simulations: 0,
    };
    assert!(
        said(
            "damper_asymmetry+contact_loss",
            "contact_loss+damper_asymmetry",
            0.95
        )
        .recovered()
    );
    assert!(said("none", "sensor", 1.0).recovered());
    assert!(!said("bump_stop", "bump_stop", 0.89).recovered());
    assert!(!said("bump_stop", "bump_stop+contact_patch", 1.0).recovered());
    assert!(!said("none", "contact_loss", 1.0).recovered());
}

#[test]
fn a_plan_out_of_range_is_refused_with_its_key() {
    for (plan, key) in [
        (
            Plan {
                classes: vec![],
                ..Plan::default()
            },
            "classes",
        ),
        (
            Plan {
                speeds: vec![-1.0],
                ..Plan::default()
            },
            "speeds",
        ),
        (
            Plan {
                duration: 5.0,
                ..Plan::default()
            },
            "duration",
        ),
        (
            Plan {
                hypotheses: 1,
                ..Plan::default()
            },
            "hypotheses",
        ),
        (
            Plan {
                rate: 10.0,
                ..Plan::default()
            },
            "rate",
        ),
        (
            Plan {
                rehearse: 7,
                ..Plan::default()
            },
            "rehearse",
        ),
    ] {
        let e = next_test(&nominal(), &evidence(0.6), &plan)
            .unwrap_err()
            .to_string();
        assert!(e.contains(&format!("plan `{key}`")), "{e}");
    }
}

#[test]
fn the_separation_is_the_least_over_every_pair_of_hypotheses() {
    // body_acc of three hypotheses, two draws each: a sine, the same sine, and a sine of
    // another frequency; the pair that agrees sets the separation
    let channels = |f: f64, a: f64| {
        let mut c = Channels {
            columns: vec![vec![0.0; 400]; frw_core::channels::N_CHANNELS],
        };
        let i = frw_core::channels::index("body_acc").unwrap();
        c.columns[i] = (0..400).map(|k| a * (f * k as f64 * 0.05).sin()).collect();
        c
    };
    let one = vec![channels(1.0, 1.0), channels(1.0, 1.01)];
    let other = vec![channels(3.0, 1.0), channels(3.0, 1.01)];
    // no texture beyond the measured road: the whole road's runs are the measured ones
    let plain = |hs: &[&Vec<Channels>]| hs.iter().map(|h| h[0].clone()).collect::<Vec<_>>();
    let pair = [one.clone(), other.clone()];
    let two = separation(&pair, &plain(&[&one, &other]), "body_acc", 1e-3, 0).unwrap();
    assert!(two > 100.0, "{two}");
    let three = separation(
        &[one.clone(), other.clone(), one.clone()],
        &plain(&[&one, &other, &one]),
        "body_acc",
        1e-3,
        0,
    )
    .unwrap();
    assert!(three < 1.0, "{three}");
    // texture the measured road misses moves the whole road's runs by more than the two
    // hypotheses differ: it blurs them
    let textured = |h: &Vec<Channels>| {
        let mut c = h[0].clone();
        let i = frw_core::channels::index("body_acc").unwrap();
        for (k, v) in c.columns[i].iter_mut().enumerate() {
            *v += 3.0 * (7.0 * k as f64 * 0.05).sin();
        }
        c
    };
    let blurred = separation(
        &pair,
        &[textured(&one), textured(&other)],
        "body_acc",
        1e-3,
        0,
    )
    .unwrap();
    assert!(blurred < 0.2, "{blurred}");
}
