use std::sync::Arc;
use frw_core::diagnose::{compare::{Case, compare}, measured::MeasuredRun};
use frw_core::scenario::Scenario;
use frw_core::twin::{Hidden, TwinOptions, make_case};
use frw_core::wheel::Contact;

fn main() {
    let e = std::env::args().nth(1).unwrap();
    let mut nominal = Scenario::default();
    nominal.wheel.contact = Some(Contact::Bilateral);
    if let Some(c) = std::env::args().nth(2) { nominal.vehicle.wheel_damping = frw_core::vehicle::PerStation::same(c.parse().unwrap()); }
    let topt = TwinOptions { noise: 0.0, param_error: 0.0, ..Default::default() };
    let (ans, [a, _]) = make_case(&nominal, Hidden::parse(&e).unwrap(), 1, &topt).unwrap();
    let ra = Arc::new(MeasuredRun::new("fit", &a.names, &a.columns, None).unwrap());
    let n = ra.len;
    for dt in [2.5e-3, 1.25e-3, 5e-4] {
        let case = Case::new(ra.clone(), &nominal.vehicle.stations, 600..n - 10, dt, (0.45, 56.0)).unwrap();
        let sim = case.simulate(&ans.truth).unwrap();
        let zero: Vec<f64> = ra.channels.iter().map(|(n, _)| ans.sensors.iter().find(|s| &s.0 == n).unwrap().1).collect();
        let c = compare(&case, &sim, None, Some(&zero));
        println!("dt {dt}: {:?}", c.nmse.iter().map(|v| format!("{v:.5}")).collect::<Vec<_>>());
    }
}
