//! How close to the trough can the train start, and how long must it run on after it, with
//! every maximum unchanged? Compares the maxima of runs with the leading wheel starting `d` m
//! before the trough (and a longer run-out) with the default start (car centre at 25 m).
//! Printed per variant: steps, run time and the largest change of any maximum against the
//! default, in % (the base gap in mm).
//!
//! ```sh
//! cargo run --release --example approach
//! ```
use rayon::prelude::*;
use slabsettle::search::{model_for_grid, trough_at_position, EnvelopeConfig};
use slabsettle::solver::run::extend_model_to_fit;
use slabsettle::solver::{simulate, Maxima, Model, Scenario};

fn vals(m: &Maxima) -> [f64; 8] {
    [
        m.car_accel_centre_m_s2,
        m.car_accel_bogie_m_s2,
        m.wheel_force_max_n,
        m.wheel_force_min_n,
        m.fastener_compression_max_n,
        m.fastener_tension_max_n,
        m.ca_pressure_max_pa,
        m.base_gap_max_m,
    ]
}

fn main() {
    let (base, _) = model_for_grid(&Model::default_model(), &EnvelopeConfig::default()).unwrap();
    let front = base.vehicle.wheel_offsets_m()[0];
    let mut cases = Vec::new();
    for v in [200.0, 350.0] {
        for l in [5.0, 8.0, 20.0, 30.0] {
            for p in [1u32, 8] {
                cases.push((v, l, p));
            }
        }
    }
    let variants: Vec<(&str, Option<f64>, f64)> = vec![
        ("default", None, 12.0),
        ("run-out 40", None, 40.0),
        ("d 10", Some(10.0), 12.0),
        ("d 5", Some(5.0), 12.0),
        ("d 2", Some(2.0), 12.0),
    ];
    let rows: Vec<String> = cases
        .par_iter()
        .map(|&(v, l, p)| {
            let s = trough_at_position(&base, l, p, 20.0).unwrap();
            let x0 = base.layout.trough_start_for_position(p).unwrap();
            let mut out = Vec::new();
            let mut reference = None;
            for (name, d, run_out) in &variants {
                let mut m = base.clone();
                m.solver.run_out_m = *run_out;
                if let Some(d) = d {
                    m.solver.car_start_m = x0 - front - d;
                }
                let sc = Scenario::new(v / 3.6, s.clone());
                let (m, _) = extend_model_to_fit(&m, std::slice::from_ref(&sc)).unwrap();
                let r = simulate(&m, &sc, &mut ()).unwrap();
                let x = vals(&r.maxima);
                let reference = reference.get_or_insert(x);
                let worst = x
                    .iter()
                    .zip(reference.iter())
                    .enumerate()
                    .map(|(i, (a, b))| if i == 7 { (a - b).abs() * 1e3 } else { ((a - b) / b).abs() * 100.0 })
                    .fold(0.0, f64::max);
                out.push(format!("{name}: {:.0} steps, {:.3} s, worst {:.4}", r.steps, r.run_time_s, worst));
            }
            format!("{v} km/h λ {l} m pos {p}: {}", out.join(" | "))
        })
        .collect();
    for r in rows {
        println!("{r}");
    }
}
