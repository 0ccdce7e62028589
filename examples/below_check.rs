//! Independent check of an envelope's first-exceedance A*: simulates equally spaced amplitudes
//! below each point's A* and lists every one that fails (there should be none).
//!
//! ```sh
//! cargo run --release --example below_check -- reports/china-hsr/envelope.json 23,24 5,6,7,8,10
//! ```
//! Arguments: the envelope.json of a run with the default vehicle, track, solver and standard
//! (checked against its provenance), the sample counts N (samples k·(amp_max − amp_min)/N,
//! k = 1.., below A*), the wavelengths to check, and optionally `design`: only the design
//! values' points (per speed and wavelength, the position with the smallest A*), so that a
//! dense sampling stays affordable (`-- envelope.json 97 5,6,7,8,10 design`). A sample at an amplitude the march already
//! probed reuses its verdict (runs are deterministic); every other sample is a new run of the
//! same model (the default model extended for the grid, as the envelope did).

use rayon::prelude::*;
use slabsettle::criteria::Standard;
use slabsettle::search::{model_for_grid, trial, trough_at_position, EnvelopeConfig};
use slabsettle::solver::Model;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("usage: below_check ENVELOPE.json N,.. L,..");
    let ns: Vec<usize> =
        args.get(2).map_or("23".into(), |s| s.clone()).split(',').map(|s| s.parse().unwrap()).collect();
    let ls: Vec<f64> =
        args.get(3).map_or("5,6,7,8,10".into(), |s| s.clone()).split(',').map(|s| s.parse().unwrap()).collect();
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    let inputs = &j["provenance"]["inputs"];
    let standard = Standard::builtin("china-hsr").unwrap().unwrap();
    assert_eq!(j["standard"]["name"], "china-hsr");
    let g = &j["grid"];
    let f = |v: &serde_json::Value| -> Vec<f64> { v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect() };
    let cfg = EnvelopeConfig {
        speeds_km_h: f(&g["speeds_km_h"]),
        wavelengths_m: f(&g["wavelengths_m"]),
        positions: g["positions"].as_array().unwrap().iter().map(|x| x.as_u64().unwrap() as u32).collect(),
        amp_min_mm: g["amp_min_mm"].as_f64().unwrap(),
        amp_max_mm: g["amp_max_mm"].as_f64().unwrap(),
        ..EnvelopeConfig::default()
    };
    let (model, _) = model_for_grid(&Model::default_model(), &cfg).unwrap();
    // The envelope's own model: the default one, extended for the grid as the envelope did.
    assert_eq!(inputs["track"], serde_json::to_value(&model.track).unwrap(), "not the default track");
    assert_eq!(inputs["vehicle"], serde_json::to_value(&model.vehicle).unwrap(), "not the default vehicle");
    assert_eq!(inputs["solver"], serde_json::to_value(&model.solver).unwrap(), "not the default solver");
    let mut jobs = Vec::new();
    let mut reused = 0;
    let points = j["points"].as_array().unwrap();
    let design_only = args.get(4).map(|s| s.as_str()) == Some("design");
    let a_of = |p: &serde_json::Value| {
        p["allowable_amplitude_mm"].as_f64().unwrap_or_else(|| p["bracket_lo_mm"].as_f64().unwrap())
    };
    let key = |p: &serde_json::Value| (p["speed_km_h"].as_f64().unwrap(), p["wavelength_m"].as_f64().unwrap());
    let is_design = |p: &serde_json::Value| {
        // The first position with the smallest A* of its speed and wavelength.
        let same: Vec<&serde_json::Value> = points.iter().filter(|q| key(q) == key(p)).collect();
        let min = same.iter().map(|q| a_of(q)).fold(f64::INFINITY, f64::min);
        same.iter().find(|q| a_of(q) == min).map(|q| q["position"] == p["position"]).unwrap_or(false)
    };
    let checked: Vec<&serde_json::Value> = points
        .iter()
        .filter(|p| ls.contains(&p["wavelength_m"].as_f64().unwrap()))
        .filter(|p| !design_only || is_design(p))
        .collect();
    for p in &checked {
        // A* (null in the file where every amplitude passes: then the bracket maximum).
        let a_star = a_of(p);
        let probes: Vec<(f64, bool)> =
            p["probes"].as_array().unwrap().iter().map(|q| (q[0].as_f64().unwrap(), q[1].as_bool().unwrap())).collect();
        for &n in &ns {
            for k in 1..n {
                let a = cfg.amp_min_mm + k as f64 * (cfg.amp_max_mm - cfg.amp_min_mm) / n as f64;
                if a >= a_star {
                    break;
                }
                match probes.iter().find(|q| q.0.to_bits() == a.to_bits()) {
                    Some(q) => {
                        reused += 1;
                        assert!(q.1, "a probe below A* failed in the file itself");
                    }
                    None => jobs.push((
                        p["speed_km_h"].as_f64().unwrap(),
                        p["wavelength_m"].as_f64().unwrap(),
                        p["position"].as_u64().unwrap() as u32,
                        a,
                        a_star,
                    )),
                }
            }
        }
    }
    eprintln!("{} points, {} samples to simulate, {reused} reused from the march", checked.len(), jobs.len());
    let fails: Vec<String> = jobs
        .par_iter()
        .filter_map(|&(v, l, pos, a, a_star)| {
            let s = trough_at_position(&model, l, pos, a).unwrap();
            let t = trial(&model, &standard, v, s, a, &[]).unwrap();
            (!t.pass).then(|| {
                format!("{v} km/h λ {l} m pos {pos}: {a:.3} mm fails ({:?}) below A* = {a_star:.3} mm", t.failed)
            })
        })
        .collect();
    for f in &fails {
        println!("FAIL {f}");
    }
    println!(
        "{} points at λ {:?} m, samples N = {:?}: {} simulated, {reused} reused, {} fail below A*",
        checked.len(),
        ls,
        ns,
        jobs.len(),
        fails.len()
    );
}
