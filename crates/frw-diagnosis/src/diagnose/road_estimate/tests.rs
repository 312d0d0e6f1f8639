use super::*;
use crate::diagnose::compare::shaped;
use crate::twin::{Hidden, TwinOptions, make_case};
use frw_core::spectra::welch;

/// A twin's fit run with nothing hidden (its sensors' own small delays and gains, 2 %
/// noise), the scenario it was made with, and the true road under the front station.
fn run_and_truth(class: RoadClass, channels: Option<&[&str]>) -> (MeasuredRun, Scenario, Vec<f64>) {
    let nominal = Scenario::default();
    let mut opt = TwinOptions {
        duration: 40.0,
        class,
        ..TwinOptions::default()
    };
    if let Some(c) = channels {
        opt.channels = c.iter().map(|s| s.to_string()).collect();
    }
    let (answer, [a, _]) = make_case(&nominal, Hidden::None, 3, &opt).unwrap();
    let run = MeasuredRun::new("fit.csv", &a.names, &a.columns, None).unwrap();
    let road = a.columns[a.names.iter().position(|n| n == "road_1").unwrap()].clone();
    (run, answer.truth, road)
}

fn db(a: f64, b: f64) -> f64 {
    10.0 * (a / b).log10()
}

/// Given the model, the road comes back from the hull's and the suspension's channels
/// alone: its band PSD within 1.5 dB of the true road's wherever the layout resolves it
/// (every band of 0.5–20 Hz with deflections at every station), and its time history
/// within a fifth of the road's rms in that band.
#[test]
fn the_road_comes_back_from_the_vehicle_s_own_channels() {
    for class in [RoadClass::B, RoadClass::E] {
        let (run, truth, road) = run_and_truth(class, None);
        let band = (0.45, 22.0);
        let est = estimate(&run, &truth, 2.5e-3, band).unwrap();
        let fs = run.fs;
        let truth_psd = welch(&road, fs, (8.0 * fs) as usize).unwrap();
        let mut checked = 0;
        for b in est
            .bands
            .iter()
            .filter(|b| b.center >= 0.5 && b.center <= 20.0)
        {
            assert!(
                b.resolved,
                "{class:?}: band {} Hz not resolved: {b:?}",
                b.center
            );
            let (lo, hi) = (b.center * 10f64.powf(-0.05), b.center * 10f64.powf(0.05));
            let t: Vec<f64> = truth_psd
                .f
                .iter()
                .zip(&truth_psd.p)
                .filter(|(f, _)| (lo..hi).contains(*f))
                .map(|(_, p)| *p)
                .collect();
            let t = t.iter().sum::<f64>() / t.len() as f64;
            let d = db(b.psd, t);
            assert!(
                d.abs() <= 1.5,
                "{class:?}: band {} Hz: {d:+.2} dB",
                b.center
            );
            checked += 1;
        }
        assert!(checked >= 15, "{checked} bands");
        // the time history in the band, past the first seconds
        let w = (3.0 * fs) as usize..run.len - (3.0 * fs) as usize;
        let e = shaped(&est.front, 0.0, fs, Some((0.5, 20.0)));
        let r = shaped(&road, 0.0, fs, Some((0.5, 20.0)));
        let err: f64 = w.clone().map(|k| (e[k] - r[k]).powi(2)).sum::<f64>();
        let pow: f64 = w.map(|k| r[k].powi(2)).sum::<f64>();
        let rel = (err / pow).sqrt();
        assert!(
            rel < 0.2,
            "{class:?}: time-domain error {rel:.3} of the road's rms"
        );
        assert_eq!(est.class, class, "{:e}", est.gd_n0);
    }
}

/// One hull accelerometer sees the road through the wheelbase filter alone: the five
/// stations' inputs nearly cancel where |Σ_i exp(−2πi·l_i/λ)| has its minima (near
/// 5W/(4k), W the wheelbase, for stations nearly evenly spaced), and the estimate names
/// wavelengths there as blind spots, where deflections at every station leave none.
#[test]
fn one_hull_accelerometer_leaves_the_wheelbase_filter_s_blind_spots() {
    let (run, truth, _) = run_and_truth(RoadClass::D, Some(&["body_acc"]));
    let est = estimate(&run, &truth, 2.5e-3, (0.45, 22.0)).unwrap();
    let s = truth.vehicle.stations;
    let w = s[0] - s[STATIONS - 1];
    let filter = |lambda: f64| -> f64 {
        s.iter()
            .map(|l| Complex64::from_polar(1.0, -2.0 * PI * l / lambda))
            .sum::<Complex64>()
            .norm()
    };
    let mut named = 0;
    for k in 1..=4 {
        // the filter's minimum within ±10 % of 5W/(4k)
        let guess = 5.0 * w / (4.0 * k as f64);
        let lambda = (0..=2000)
            .map(|j| guess * (0.9 + 0.2 * j as f64 / 2000.0))
            .min_by(|a, b| filter(*a).total_cmp(&filter(*b)))
            .unwrap();
        if est
            .blind_spots
            .iter()
            .any(|(long, short)| *long >= lambda / 1.02 && *short <= lambda * 1.02)
        {
            named += 1;
        }
    }
    assert!(
        named >= 2,
        "{named} of 4 minima named among {:?}",
        est.blind_spots
    );
    // and between the minima the road is resolved
    assert!(est.bands.iter().filter(|b| b.resolved).count() >= 10);
    let (run, truth, _) = run_and_truth(RoadClass::D, None);
    let all = estimate(&run, &truth, 2.5e-3, (0.45, 22.0)).unwrap();
    assert!(all.blind_spots.is_empty(), "{:?}", all.blind_spots);
}
