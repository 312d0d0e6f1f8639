//! Any bytes as a scenario file: parsing and validation must return Ok or a clear error,
//! never panic or hang. A valid scenario must also build its simulation (road included)
//! whenever the run is short enough to afford in a fuzz iteration.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(sf) = frw_io::scenario_file::ScenarioFile::parse(text, Path::new("fuzz.toml")) {
        let s = &sf.scenario;
        if s.road.profile.is_none() && s.steps() < 20_000 && s.distance().is_ok_and(|d| d < 2_000.0) {
            let _ = sf.simulation().and_then(|sim| Ok(sim.run_collect()?));
        }
    }
});
