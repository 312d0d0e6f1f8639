use frw_core::diagnose::{Options, diagnose, measured::MeasuredRun};
use frw_core::scenario::Scenario;
use frw_core::twin::{Hidden, TwinOptions, make_case};
use frw_core::wheel::Contact;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mut nominal = Scenario::default();
    nominal.wheel.contact = Some(Contact::Bilateral);
    let hidden = Hidden::parse(&args[1]).unwrap();
    let seed: u64 = args.get(2).map_or(1, |s| s.parse().unwrap());
    let topt = TwinOptions::default();
    let t0 = std::time::Instant::now();
    let (ans, [a, b]) = make_case(&nominal, hidden, seed, &topt).unwrap();
    let t1 = t0.elapsed();
    let ra = MeasuredRun::new("fit", &a.names, &a.columns, None).unwrap();
    let rb = MeasuredRun::new("hold", &b.names, &b.columns, None).unwrap();
    let d = diagnose(&nominal, ra, Some(rb), &Options::default()).unwrap();
    println!("truth {} {:?}  twin {:?} diag {:?} sims {}", ans.effect, ans.magnitude, t1, t0.elapsed() - t1, d.simulations);
    for c in &d.candidates {
        println!("  {:<30} fit {:.5} hold {:.5} gain {:+.3} {:?}", c.name, c.fit_cost, c.holdout_cost, c.gain,
            c.params.iter().skip(7).map(|p| (p.value, p.sigma)).collect::<Vec<_>>());
    }
    println!("  verdict {} {:?} conf {:.2} margin {:.3} low {} msg {}", d.verdict.kind, d.verdict.effects, d.verdict.confidence, d.verdict.margin, d.verdict.low_confidence, d.verdict.message);
    for (a, b) in d.gap_holdout.channels.iter().zip(&d.shrink.channels) { println!("    {:<12} nominal nrmse {:.3} after {:.3} coh {:.4}", a.channel, a.nrmse, b.after, a.coherent_nmse); }
    println!("  nominal {:.5} null {:.5} chosen {:.5}; coh nominal {:.4}", d.shrink.nominal_cost, d.shrink.null_cost, d.shrink.chosen_cost, d.gap_holdout.coherent_nmse);
}
