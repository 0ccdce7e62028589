use slabsettle::model::{CosineTrough, Settlement};
use slabsettle::solver::{simulate, Model, Scenario};
use std::time::Instant;
fn main() {
    let t = Instant::now();
    let model = Model::default_model();
    println!("model {:?}", t.elapsed());
    let t = Instant::now();
    let om = model.omega_max_rad_s(true);
    println!("omega {om} {:?}", t.elapsed());
    let x0 = model.layout.trough_start_for_position(1).unwrap();
    let sc = Scenario::new(
        300.0 / 3.6,
        Settlement::Cosine(CosineTrough {
            start_m: x0,
            wavelength_m: 20.0,
            amplitude_m: 0.02,
        }),
    );
    let r = simulate(&model, &sc, Some(om), &mut ()).unwrap();
    let s = slabsettle::output::Summary::new(&model, &sc, &r);
    println!("{}", serde_json::to_string_pretty(&s).unwrap());
    println!("static its {:?}", r.static_iterations);
}
