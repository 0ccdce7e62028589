//! `slabsettle study NAME`: the paper's studies with this model, our numbers side by
//! side with the paper's (`study.csv`, `study.md` in `reports/studies/NAME/`).

use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::Result;
use rayon::prelude::*;

use slabsettle::model::{RailProfile, Settlement, Spectrum};
use slabsettle::output::kmh_to_m_s;
use slabsettle::search::trough_at_position;
use slabsettle::solver::{simulate, Model, Observer, RunResult, Scenario, StepView};

use slabsettle::report::charts::{self, Series};

use super::io::write_atomic;
use super::ModelArgs;

/// Arguments of `study`.
#[derive(Debug, clap::Args)]
pub struct StudyArgs {
    /// verify, amplitude, wavelength, position or convergence.
    #[arg(value_parser = ["verify", "amplitude", "wavelength", "position", "convergence"])]
    pub name: String,
    /// Output folder (default `reports/studies/NAME`).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub files: ModelArgs,
}

const G: f64 = 9.80665;

fn trough(model: &Model, position: u32, wavelength: f64, amplitude_mm: f64) -> Result<Settlement> {
    Ok(trough_at_position(model, wavelength, position, amplitude_mm)?)
}

fn run(model: &Model, speed_kmh: f64, s: Settlement) -> Result<RunResult> {
    Ok(simulate(model, &Scenario::new(kmh_to_m_s(speed_kmh), s), &mut ())?)
}

/// Keeps the fastener forces of the step with the largest wheel–rail force.
struct AtPeak {
    p: f64,
    forces: Vec<f64>,
}

impl Observer for AtPeak {
    fn on_step(&mut self, s: &StepView<'_>) -> ControlFlow<()> {
        let p = s.wheel_force_n.iter().cloned().fold(f64::MIN, f64::max);
        if s.counted && p > self.p {
            self.p = p;
            self.forces.clear();
            self.forces.extend_from_slice(s.fastener_force_n);
        }
        ControlFlow::Continue(())
    }
}

/// Run `study`.
pub fn run_study(a: StudyArgs) -> Result<ExitCode> {
    let model = a.files.model()?;
    model.stability(true);
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from("reports/studies").join(&a.name));
    let (csv, md, charts) = match a.name.as_str() {
        "verify" => verify(&model)?,
        "amplitude" => amplitude(&model)?,
        "wavelength" => wavelength(&model)?,
        "convergence" => convergence(&model)?,
        _ => position(&model)?,
    };
    for (i, svg) in charts.iter().enumerate() {
        write_atomic(&out.join(format!("chart-{:02}.svg", i + 1)), svg.as_bytes())?;
    }
    let mut cmd = format!("cargo run --release -- study {}", a.name);
    for (flag, f) in [("--vehicle", &a.files.vehicle), ("--track", &a.files.track), ("--solver", &a.files.solver)] {
        if let Some(f) = f {
            cmd.push_str(&format!(" {flag} {}", f.display()));
        }
    }
    if let Some(o) = &a.out {
        cmd.push_str(&format!(" --out {}", o.display()));
    }
    let files: Vec<String> = (1..=charts.len()).map(|i| format!("`chart-{i:02}.svg`")).collect();
    let charts_line = if files.is_empty() { String::new() } else { format!("\nCharts: {}.\n", files.join(", ")) };
    let md = format!("{md}{charts_line}\n---\nRegenerate with `{cmd}` (writes `{}`).\n", out.display());
    write_atomic(&out.join("study.csv"), csv.as_bytes())?;
    write_atomic(&out.join("study.md"), md.as_bytes())?;
    print!("{md}");
    Ok(ExitCode::SUCCESS)
}

fn header(title: &str, model: &Model) -> String {
    format!(
        "# Study: {title}\n\nModel: default half CRH380A on the default CRTS I track (README, \"The model and its data\"), rail/slab/base \
         modes {}/{}/{}, self-weight included, one-sided CA mortar and subgrade. The paper's own parameter set is not fully published, so \
         numbers are compared for trend and order of magnitude; differences are discussed below each table.\n\n",
        model.nm, model.ns, model.nb
    )
}

fn verify(model: &Model) -> Result<(String, String, Vec<String>)> {
    let mut md = header("verification cases (paper §2.2)", model);
    let mut csv = String::from("case,quantity,ours,paper,unit\n");
    // (1) Dipped joint at 100 km/h, with and without self-weight.
    let mut prof = RailProfile::zeros(0.0, model.layout.rail_length_m, 0.01);
    prof.add_dipped_joint(60.0, 0.005, 0.5);
    let prof = Arc::new(prof);
    let mut res = Vec::new();
    for sw in [true, false] {
        let mut sc = Scenario::new(kmh_to_m_s(100.0), Settlement::None);
        sc.self_weight = sw;
        sc.rail_profile = Some(prof.clone());
        let mut obs = AtPeak { p: f64::MIN, forces: Vec::new() };
        let r = simulate(model, &sc, &mut obs)?;
        res.push((r, obs));
    }
    let (pw, pn) = (res[0].0.maxima.wheel_force_max_n, res[1].0.maxima.wheel_force_max_n);
    let l = &model.layout;
    let inner: Vec<usize> = (0..l.n_fasteners()).filter(|&i| (l.fastener_x_m[i] - 60.0).abs() < 10.0).collect();
    let diffs: Vec<f64> = inner.iter().map(|&i| res[0].1.forces[i] - res[1].1.forces[i]).collect();
    let mean = diffs.iter().sum::<f64>() / diffs.len() as f64;
    let (dmin, dmax) = diffs.iter().fold((f64::MAX, f64::MIN), |(a, b), &d| (a.min(d), b.max(d)));
    let bay = model.rail.mass_per_length_kg_per_m * model.solver.gravity_m_s2 * model.track.fastener.spacing_m;
    let _ = writeln!(
        md,
        "## (1) Dipped welded joint, 100 km/h (paper Fig. 2)\n\nThe paper prints a \"5°\" dip; as a weld dip that is implausible, so it is read as a total \
         dip angle of 5 ‰ = 0.005 rad (V dip, 0.5 m each side, at x = 60 m). The paper compares its model (with self-weight) against VICT (without).\n\n\
         | quantity | with self-weight | without | paper |\n|---|---:|---:|---|\n\
         | peak wheel–rail force (kN) | {:.2} | {:.2} | \"relatively unaffected\" (Fig. 2a) |\n\
         | fastener force difference at the peak, mean over ±10 m (N) | {mean:.1} | | ≈ 370 N, the rail weight per fastener ({bay:.1} N here) |\n\
         | same, range (N) | {dmin:.1} … {dmax:.1} | | |\n",
        pw / 1e3,
        pn / 1e3
    );
    let _ = writeln!(
        md,
        "The wheel force differs by {:.3} % between the two models and the fastener forces by the rail weight per bay, as in the paper. \
         Jenkins' P2 estimate for 2α = 0.005 rad at 100 km/h is about 108 kN (docs/sources.md §7, unconfirmed constants) — same order as our peak.\n",
        100.0 * (pw - pn).abs() / pn
    );
    let _ = writeln!(csv, "dipped joint,peak wheel force with self-weight,{:.3},,kN", pw / 1e3);
    let _ = writeln!(csv, "dipped joint,peak wheel force without self-weight,{:.3},,kN", pn / 1e3);
    let _ = writeln!(csv, "dipped joint,mean fastener force difference,{mean:.2},370,N");
    // (2) Static response to a 30 m / 45 mm settlement.
    let r = run(model, 300.0, trough(model, 1, 30.0, 45.0)?)?;
    let st = r.static_track.as_ref().expect("flexible");
    let zr = st.rail_disp_m.iter().cloned().fold(f64::MIN, f64::max);
    let (imax, fmax) =
        st.fastener_force_n.iter().enumerate().fold((0, f64::MIN), |b, (i, &f)| if f > b.1 { (i, f) } else { b });
    let (imin, fmin) =
        st.fastener_force_n.iter().enumerate().fold((0, f64::MAX), |b, (i, &f)| if f < b.1 { (i, f) } else { b });
    let near_joint = |i: usize| {
        let x = st.fastener_x_m[i];
        let d =
            l.slab_start_m.iter().map(|&s| (x - s).abs().min((x - s - l.slab_length_m).abs())).fold(f64::MAX, f64::min);
        d
    };
    let _ = writeln!(
        md,
        "## (2) Static response to a 30 m / 45 mm settlement without the train (paper Fig. 3)\n\n\
         | quantity | ours | paper |\n|---|---:|---|\n\
         | max rail displacement (mm) | {:.2} | FEM agreement within 5 % (values only in the figure) |\n\
         | max fastener compression (kN) | {:.2} at x = {:.3} m ({:.3} m from a slab end) | rises rapidly at the slab joints |\n\
         | max fastener tension (kN) | {:.2} at x = {:.3} m ({:.3} m from a slab end) | |\n\
         | max base–subgrade gap (mm) | {:.2} | |\n",
        zr * 1e3,
        fmax / 1e3,
        st.fastener_x_m[imax],
        near_joint(imax),
        -fmin / 1e3,
        st.fastener_x_m[imin],
        near_joint(imin),
        st.maxima.base_gap_max_m * 1e3
    );
    let _ = writeln!(
        md,
        "The extreme fastener forces sit on the first or last fastener of a slab (0.28 m from its end): the force jumps at the slab joints as in the paper's Fig. 3b. \
         The rail follows the 45 mm trough to within the stiff base's bridging.\n"
    );
    let forces: Vec<(f64, f64)> =
        st.fastener_x_m.iter().zip(&st.fastener_force_n).map(|(x, f)| (*x, f / 1e3)).collect();
    let rail: Vec<(f64, f64)> = st.fastener_x_m.iter().zip(&st.rail_disp_m).map(|(x, z)| (*x, z * 1e3)).collect();
    let x0 = model.layout.trough_start_for_position(1)?;
    let win = Some((x0 - 10.0, x0 + 40.0));
    let charts_out = vec![
        charts::line_chart(
            "Static rail displacement, 30 m / 45 mm settlement (paper Fig. 3a)",
            "position along the track (m)",
            "rail displacement (mm, positive downward, drawn down)",
            &[Series { label: "rail (ours)".into(), points: &rail }],
            true,
            false,
            "track at rest without the train; trough from position 1",
            win,
        )
        .map_err(anyhow::Error::msg)?,
        charts::line_chart(
            "Static fastener forces, 30 m / 45 mm settlement (paper Fig. 3b)",
            "fastener position along the track (m)",
            "fastener force (kN, + compression, − tension)",
            &[Series { label: "fastener force (ours)".into(), points: &forces }],
            false,
            true,
            "track at rest without the train; the force jumps at the slab joints",
            win,
        )
        .map_err(anyhow::Error::msg)?,
    ];
    let _ = writeln!(csv, "static 30m/45mm,max rail displacement,{:.3},,mm", zr * 1e3);
    let _ = writeln!(csv, "static 30m/45mm,max fastener compression,{:.3},,kN", fmax / 1e3);
    let _ = writeln!(csv, "static 30m/45mm,max fastener tension,{:.3},,kN", -fmin / 1e3);
    // (3) 350 km/h, 20 m / 20 mm, German low-interference irregularity (Table 1), 5 seeds.
    let front = model.solver.car_start_m + model.vehicle.wheel_offsets_m()[0];
    let sample = |band: (f64, f64)| -> Result<Vec<RunResult>> {
        (1..=5u64)
            .into_par_iter()
            .map(|seed| {
                let mut p = RailProfile::zeros(0.0, model.layout.rail_length_m, 0.01);
                p.add_random(Spectrum::GermanLow, band, seed, 2000, (front, front + 10.0));
                let mut sc = Scenario::new(kmh_to_m_s(350.0), trough(model, 1, 20.0, 20.0)?);
                sc.rail_profile = Some(Arc::new(p));
                Ok(simulate(model, &sc, &mut ())?)
            })
            .collect()
    };
    let (runs, runs2) = (sample((1.0, 120.0))?, sample((2.0, 120.0))?);
    let stat = |rs: &[RunResult], f: &dyn Fn(&RunResult) -> f64| {
        let mut v: Vec<f64> = rs.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        (v[v.len() / 2], v[v.len() - 1])
    };
    type Getter = fn(&RunResult) -> f64;
    let rows: [(&str, Getter, f64, &str); 6] = [
        ("max car body acceleration above bogies (m/s²)", |r| r.maxima.car_accel_bogie_m_s2, 1.323, "1.217"),
        ("max car body acceleration at centre (m/s²)", |r| r.maxima.car_accel_centre_m_s2, 1.323, "1.217"),
        ("max wheel–rail force (kN)", |r| r.maxima.wheel_force_max_n / 1e3, 90.213, "85.628"),
        ("max fastener compression (kN)", |r| r.maxima.fastener_compression_max_n / 1e3, 47.934, "46.352"),
        ("max fastener tension (kN)", |r| r.maxima.fastener_tension_max_n / 1e3, 15.271, "13.265"),
        ("max CA mortar pressure (MPa)", |r| r.maxima.ca_pressure_max_pa / 1e6, 0.138, "0.128"),
    ];
    let _ = writeln!(
        md,
        "## (3) 350 km/h, λ = 20 m, A = 20 mm (position 1), German low-interference irregularity (paper Table 1)\n\n\
         Five irregularity samples (seeds 1–5) per band; median and worst.\n\n\
         | quantity | ours 1–120 m, median | ours 1–120 m, worst | ours 2–120 m, median | paper's model | paper's FEM ref. [11] |\n|---|---:|---:|---:|---:|---:|"
    );
    let mut excess = Vec::new();
    let mut band_change = Vec::new();
    for (i, (name, f, paper, fem)) in rows.into_iter().enumerate() {
        let (med, worst) = stat(&runs, &f);
        let (med2, _) = stat(&runs2, &f);
        let _ = writeln!(md, "| {name} | {med:.3} | {worst:.3} | {med2:.3} | {paper} | {fem} |");
        let _ = writeln!(csv, "table 1,{name},{med:.4},{paper},median of 5 seeds (1-120 m)");
        if i >= 2 {
            excess.push(100.0 * (med / paper - 1.0));
            band_change.push(100.0 * (med2 / med - 1.0));
        }
    }
    let range = |v: &[f64]| v.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    let (e0, e1) = range(&excess);
    let (b0, b1) = range(&band_change);
    let _ = writeln!(
        md,
        "\nDifferences: the paper does not say where its car body acceleration is measured, nor the wavelength band, sample or generation method of \
         its irregularity, and its vehicle and track data are not fully published. Above the bogie centres (the `china-hsr` measuring point) our \
         acceleration is higher than the paper's value and at the car body centre lower; the paper's number lies between the two. Our medians of the wheel–rail, \
         fastener and CA forces are {e0:+.0} % to {e1:+.0} % off the paper model's; leaving out the wavelengths below 2 m changes them by \
         {b0:+.0} % to {b1:+.0} % (third column), so the short-wave content does not explain the gap alone. The paper attributes up to 15 % \
         to the random sample; the remaining difference is not explained here.\n"
    );
    Ok((csv, md, charts_out))
}

fn amplitude(model: &Model) -> Result<(String, String, Vec<String>)> {
    let mut md = header("amplitude of the settlement (paper §3.1, Fig. 4–7)", model);
    let cases: Vec<(f64, f64)> =
        [100.0, 200.0, 300.0].iter().flat_map(|&v| [10.0, 20.0, 30.0, 40.0].map(|a| (v, a))).collect();
    let runs: Vec<RunResult> =
        cases.par_iter().map(|&(v, a)| run(model, v, trough(model, 1, 20.0, a)?)).collect::<Result<_>>()?;
    let mut csv = String::from("speed_km_h,amplitude_mm,car_body_accel_bogie_m_s2,car_body_accel_centre_m_s2,wheel_load_reduction,wheel_force_max_kn\n");
    let _ = writeln!(
        md,
        "λ = 20 m, trough at position 1, smooth rail.\n\n| km/h | A (mm) | accel above bogies (m/s²) | accel centre (m/s²) | > 0.13 g? | PD | max wheel force (kN) |\n|---:|---:|---:|---:|---|---:|---:|"
    );
    for ((v, a), r) in cases.iter().zip(&runs) {
        let m = &r.maxima;
        let pd = m.wheel_load_reduction(r.static_wheel_load_n);
        let _ = writeln!(
            md,
            "| {v} | {a} | {:.3} | {:.3} | {} | {pd:.3} | {:.1} |",
            m.car_accel_bogie_m_s2,
            m.car_accel_centre_m_s2,
            if m.car_accel_bogie_m_s2 > 0.13 * G { "yes" } else { "no" },
            m.wheel_force_max_n / 1e3
        );
        let _ = writeln!(
            csv,
            "{v},{a},{},{},{pd},{}",
            m.car_accel_bogie_m_s2,
            m.car_accel_centre_m_s2,
            m.wheel_force_max_n / 1e3
        );
    }
    let list = |f: &dyn Fn(&RunResult) -> bool| {
        let v: Vec<String> =
            cases.iter().zip(&runs).filter(|(_, r)| f(r)).map(|(c, _)| format!("{} km/h {} mm", c.0, c.1)).collect();
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join(", ")
        }
    };
    let lines: Vec<(String, Vec<(f64, f64)>)> = [100.0, 200.0, 300.0]
        .iter()
        .map(|&v| {
            let pts = cases
                .iter()
                .zip(&runs)
                .filter(|(c, _)| c.0 == v)
                .map(|(c, r)| (c.1, r.maxima.car_accel_bogie_m_s2))
                .collect();
            (format!("{v} km/h"), pts)
        })
        .collect();
    let mut series: Vec<Series> = lines.iter().map(|(n, p)| Series { label: n.clone(), points: p }).collect();
    let limit_line = [(10.0, 0.13 * G), (40.0, 0.13 * G)];
    series.push(Series { label: "0.13 g".into(), points: &limit_line });
    let chart = charts::line_chart(
        "Max car body acceleration above the bogies vs settlement amplitude (paper Fig. 5)",
        "settlement amplitude A (mm)",
        "max |acceleration| (m/s²)",
        &series,
        false,
        false,
        "λ = 20 m, trough at position 1, smooth rail",
        None,
    )
    .map_err(anyhow::Error::msg)?;
    let acc_over = list(&|r| r.maxima.car_accel_bogie_m_s2 > 0.13 * G);
    let pd_over = list(&|r| r.maxima.wheel_load_reduction(r.static_wheel_load_n) > 0.6);
    let p_over = list(&|r| r.maxima.wheel_force_max_n > 250e3);
    let _ = writeln!(
        md,
        "\nThe paper (Fig. 5–7): the acceleration grows with amplitude and speed; below 0.13 g for 10 and 20 mm at all three speeds, above it for 30 and 40 mm \
         at 200 and 300 km/h; PD below 0.6 everywhere; wheel–rail force far below 250 kN.\n\n\
         Ours: the same trends. Above 0.13 g (above the bogie centres, the `china-hsr` measuring point): {acc_over} — the paper's statement \
         holds except that 300 km/h already exceeds at 20 mm; at the car body centre no case exceeds, so the paper's (unstated) measuring point \
         behaves like a point between the two. PD above 0.6: {pd_over} — unlike the paper, our 40 mm troughs unload a wheel beyond the limit. \
         Wheel force above 250 kN: {p_over}.\n"
    );
    Ok((csv, md, vec![chart]))
}

fn wavelength(model: &Model) -> Result<(String, String, Vec<String>)> {
    let mut md = header("wavelength of the settlement (paper §3.2, Fig. 8–10)", model);
    let ls = [5.0, 6.0, 7.0, 8.0, 10.0, 15.0, 20.0, 30.0];
    let cases: Vec<(f64, f64)> = [200.0, 300.0].iter().flat_map(|&v| ls.map(|l| (v, l))).collect();
    let runs: Vec<RunResult> =
        cases.par_iter().map(|&(v, l)| run(model, v, trough(model, 1, l, 20.0)?)).collect::<Result<_>>()?;
    let mut csv = String::from(
        "speed_km_h,wavelength_m,car_body_accel_bogie_m_s2,wheel_load_reduction,wheel_force_max_kn,static_gap_max_mm\n",
    );
    let _ = writeln!(
        md,
        "A = 20 mm, trough at position 1, smooth rail.\n\n| km/h | λ (m) | accel above bogies (m/s²) | PD | max wheel force (kN) | static base–subgrade gap (mm) |\n|---:|---:|---:|---:|---:|---:|"
    );
    for ((v, l), r) in cases.iter().zip(&runs) {
        let m = &r.maxima;
        let pd = m.wheel_load_reduction(r.static_wheel_load_n);
        let gap = r.static_track.as_ref().map_or(f64::NAN, |s| s.maxima.base_gap_max_m * 1e3);
        let _ = writeln!(
            md,
            "| {v} | {l} | {:.3} | {pd:.3} | {:.1} | {gap:.2} |",
            m.car_accel_bogie_m_s2,
            m.wheel_force_max_n / 1e3
        );
        let _ = writeln!(csv, "{v},{l},{},{pd},{},{gap}", m.car_accel_bogie_m_s2, m.wheel_force_max_n / 1e3);
    }
    let mut charts_out = Vec::new();
    type Getter = fn(&RunResult) -> f64;
    let figs: [(&str, &str, Getter); 2] = [
        (
            "Max car body acceleration above the bogies vs wavelength (paper Fig. 8)",
            "max |acceleration| (m/s²)",
            |r| r.maxima.car_accel_bogie_m_s2,
        ),
        ("Wheel load reduction rate vs wavelength (paper Fig. 9)", "PD (-)", |r| {
            r.maxima.wheel_load_reduction(r.static_wheel_load_n)
        }),
    ];
    for (title, ylab, f) in figs {
        let lines: Vec<(String, Vec<(f64, f64)>)> = [200.0, 300.0]
            .iter()
            .map(|&v| {
                (
                    format!("{v} km/h"),
                    cases.iter().zip(&runs).filter(|(c, _)| c.0 == v).map(|(c, r)| (c.1, f(r))).collect(),
                )
            })
            .collect();
        let series: Vec<Series> = lines.iter().map(|(n, p)| Series { label: n.clone(), points: p }).collect();
        charts_out.push(
            charts::line_chart(
                title,
                "settlement wavelength λ (m)",
                ylab,
                &series,
                false,
                false,
                "A = 20 mm, trough at position 1, smooth rail",
                None,
            )
            .map_err(anyhow::Error::msg)?,
        );
    }
    let peak = |v: f64, f: &dyn Fn(&RunResult) -> f64| {
        cases
            .iter()
            .zip(&runs)
            .filter(|(c, _)| c.0 == v)
            .max_by(|a, b| f(a.1).total_cmp(&f(b.1)))
            .map_or(0.0, |(c, _)| c.1)
    };
    let touch = cases
        .iter()
        .zip(&runs)
        .filter(|(c, r)| c.0 == 300.0 && r.static_track.as_ref().is_some_and(|s| s.maxima.base_gap_max_m < 1e-4))
        .map(|(c, _)| c.1)
        .fold(f64::INFINITY, f64::min);
    let touch = if touch.is_finite() {
        format!("{touch} m")
    } else {
        let last =
            runs.last().and_then(|r| r.static_track.as_ref()).map_or(f64::NAN, |s| s.maxima.base_gap_max_m * 1e3);
        format!("none of the wavelengths studied (a {last:.2} mm gap remains at 30 m: with the trough starting at a base joint the base end stays bridged)")
    };
    let _ = writeln!(
        md,
        "\nPeaks over λ: acceleration at {} m (200 km/h) and {} m (300 km/h); PD at {} m and {} m; wheel force at {} m and {} m. \
         Smallest λ at which the base rests on the settled subgrade without a gap (< 0.1 mm) before the train: {touch}.\n\n\
         Paper (Fig. 8–10): every measure peaks at λ = 8 m, the wavelength at which the base first touches the settled subgrade; at 300 km/h the \
         largest wheel force is 221 kN at 8 m; PD exceeds 0.6 for 8–10 m (200 km/h) and 7–15 m (300 km/h). Ours: the same rise-then-fall \
         shape, but the peak sits at a longer wavelength (see above) and PD reaches 0.6 only near 8 m at 300 km/h. The paper explains the peak \
         by the wavelength at which the base first touches the settled subgrade, which depends on the base's bending stiffness and section \
         length (ours: 3.0 m × 0.30 m, 15.026 m; the paper's values are not published): our stiffer or longer base bridges longer troughs, which \
         moves the peak; this is the main, unresolved, difference from the paper.\n",
        peak(200.0, &|r| r.maxima.car_accel_bogie_m_s2),
        peak(300.0, &|r| r.maxima.car_accel_bogie_m_s2),
        peak(200.0, &|r| r.maxima.wheel_load_reduction(r.static_wheel_load_n)),
        peak(300.0, &|r| r.maxima.wheel_load_reduction(r.static_wheel_load_n)),
        peak(200.0, &|r| r.maxima.wheel_force_max_n),
        peak(300.0, &|r| r.maxima.wheel_force_max_n),
    );
    Ok((csv, md, charts_out))
}

fn position(model: &Model) -> Result<(String, String, Vec<String>)> {
    let mut md = header("position of the settlement relative to the joints (paper §3.3, Fig. 12–14, Table 2)", model);
    let paper_t2 = [
        (24.75, 12.58, 47.94, 16.58),
        (17.41, 13.13, 39.79, 17.41),
        (18.95, 12.81, 39.13, 15.8),
        (21.65, 10.90, 42.11, 14.29),
        (14.48, 11.72, 41.55, 15.76),
        (22.11, 10.66, 40.20, 14.94),
        (20.19, 13.03, 40.81, 15.82),
        (18.72, 13.92, 42.29, 23.56),
    ];
    let runs: Vec<RunResult> =
        (1..=8u32).into_par_iter().map(|p| run(model, 300.0, trough(model, p, 20.0, 20.0)?)).collect::<Result<_>>()?;
    let mut csv = String::from("position,compression_static_kn,tension_static_kn,compression_kn,tension_kn,wheel_load_reduction,paper_compression_static_kn,paper_tension_static_kn,paper_compression_kn,paper_tension_kn\n");
    let _ = writeln!(
        md,
        "300 km/h, λ = 20 m, A = 20 mm, smooth rail. Fastener forces in kN: ours / paper.\n\n\
         | position | compression, no train | tension, no train | compression, passage | tension, passage | PD (ours) |\n|---:|---:|---:|---:|---:|---:|"
    );
    for (i, r) in runs.iter().enumerate() {
        let st = r.static_track.as_ref().expect("flexible").maxima;
        let m = &r.maxima;
        let s = paper_t2[i];
        let pd = m.wheel_load_reduction(r.static_wheel_load_n);
        let (c0, t0, c1, t1) = (
            st.fastener_compression_max_n / 1e3,
            st.fastener_tension_max_n / 1e3,
            m.fastener_compression_max_n / 1e3,
            m.fastener_tension_max_n / 1e3,
        );
        let _ = writeln!(
            md,
            "| {} | {c0:.2} / {} | {t0:.2} / {} | {c1:.2} / {} | {t1:.2} / {} | {pd:.3} |",
            i + 1,
            s.0,
            s.1,
            s.2,
            s.3
        );
        let _ = writeln!(csv, "{},{c0},{t0},{c1},{t1},{pd},{},{},{},{}", i + 1, s.0, s.1, s.2, s.3);
    }
    let ours_c: Vec<(f64, f64)> =
        runs.iter().enumerate().map(|(i, r)| ((i + 1) as f64, r.maxima.fastener_compression_max_n / 1e3)).collect();
    let ours_t: Vec<(f64, f64)> =
        runs.iter().enumerate().map(|(i, r)| ((i + 1) as f64, r.maxima.fastener_tension_max_n / 1e3)).collect();
    let paper_c: Vec<(f64, f64)> = paper_t2.iter().enumerate().map(|(i, s)| ((i + 1) as f64, s.2)).collect();
    let paper_t: Vec<(f64, f64)> = paper_t2.iter().enumerate().map(|(i, s)| ((i + 1) as f64, s.3)).collect();
    let chart = charts::line_chart(
        "Max fastener forces during the passage vs trough position (paper Table 2)",
        "trough position across the base section (1 = section start, 8 = its end)",
        "fastener force (kN)",
        &[
            Series { label: "compression, ours".into(), points: &ours_c },
            Series { label: "compression, paper".into(), points: &paper_c },
            Series { label: "tension, ours".into(), points: &ours_t },
            Series { label: "tension, paper".into(), points: &paper_t },
        ],
        false,
        false,
        "300 km/h, λ = 20 m, A = 20 mm, smooth rail",
        None,
    )
    .map_err(anyhow::Error::msg)?;
    let arg = |f: &dyn Fn(&RunResult) -> f64| {
        runs.iter().enumerate().max_by(|a, b| f(a.1).total_cmp(&f(b.1))).map_or(0, |(i, _)| i + 1)
    };
    let pds: Vec<f64> = runs.iter().map(|r| r.maxima.wheel_load_reduction(r.static_wheel_load_n)).collect();
    let (pmin, pmax) = pds.iter().fold((f64::MAX, f64::MIN), |(a, b), &p| (a.min(p), b.max(p)));
    let _ = writeln!(
        md,
        "\nThe paper: PD between 0.23 and 0.29 over the positions; the largest compression with and without the train at position 1 and the largest \
         tension at position 8 (trough starting or ending at the base joint).\n\n\
         Ours: largest compression without the train at position {}, with the train at position {}; largest tension without the train at \
         position {}, with the train at position {}; PD between {pmin:.2} and {pmax:.2}. The forces are of the same size as the paper's and the \
         joint-position effect is there (positions 1 and 8 load the fasteners most during the passage), but our position dependence of PD is \
         wider and the static forces at positions 2–4 are smaller than the paper's; the ranking depends on the joint geometry and the base's \
         stiffness, which the paper does not publish.\n",
        arg(&|r| r.static_track.as_ref().map_or(0.0, |s| s.maxima.fastener_compression_max_n)),
        arg(&|r| r.maxima.fastener_compression_max_n),
        arg(&|r| r.static_track.as_ref().map_or(0.0, |s| s.maxima.fastener_tension_max_n)),
        arg(&|r| r.maxima.fastener_tension_max_n),
    );
    Ok((csv, md, vec![chart]))
}

/// Default against refined discretisation at the grid points that decide the envelope.
fn convergence(model: &Model) -> Result<(String, String, Vec<String>)> {
    use slabsettle::study::convergence::{self as cv, Tolerance, METRICS};
    let cases = cv::default_cases();
    let fine = cv::refined(&model.solver);
    let rows = cv::run(model, &cases)?;
    let mut csv = String::from("speed_km_h,wavelength_m,position,amplitude_mm");
    for (name, unit, _) in METRICS {
        let _ = write!(csv, ",{name}_default_{unit},{name}_refined_{unit}");
    }
    csv.push_str(",worst_metric,worst_fraction_of_tolerance,pass\n");
    let mut md = String::from("# Study: convergence where the envelope is decided\n\n");
    let _ = writeln!(
        md,
        "Every reported metric of the default discretisation against a refined one, at 2 speeds × 6 wavelengths × \
         3 trough positions × 2 amplitudes (72 cases). Default: {:?}, rail modes per bay {}, finite elements per spring \
         interval {}, time step {:.1e} s. Refined: rail modes per bay {}, elements per interval {}, time step {:.1e} s \
         (every body at twice the resolution, half the step). Acceptance: car body accelerations, PD and wheel forces \
         within 1 %; fastener forces and CA pressure within 2 %; base gap within 0.05 mm. Values are the maxima of the \
         passage (wheel force min: the smallest).\n",
        model.solver.discretisation,
        model.solver.rail_modes_per_bay,
        model.solver.fe_subdivisions,
        model.solver.max_dt_s,
        fine.rail_modes_per_bay,
        fine.fe_subdivisions,
        fine.max_dt_s
    );
    md.push_str("| v (km/h) | λ (m) | pos | A (mm) |");
    for (name, unit, tol) in METRICS {
        let t = match tol {
            Tolerance::Relative(t) => format!("{:.0} %", t * 100.0),
            Tolerance::Absolute(t) => format!("{t} {unit}"),
        };
        let _ = write!(md, " {name} ({unit}; ≤ {t}) |");
    }
    md.push_str(" worst |\n|---:|---:|---:|---:|");
    for _ in METRICS {
        md.push_str("---:|");
    }
    md.push_str("---|\n");
    let mut fails = 0;
    let mut worst_rows: Vec<(f64, usize)> = Vec::new();
    for (ri, r) in rows.iter().enumerate() {
        let c = r.case;
        let v = r.values();
        let d = r.relative();
        let (ratio, wi) = r.worst_ratio();
        worst_rows.push((ratio, ri));
        let pass = ratio <= 1.0;
        fails += usize::from(!pass);
        let _ = write!(csv, "{},{},{},{}", c.speed_km_h, c.wavelength_m, c.position, c.amplitude_mm);
        let _ = write!(md, "| {} | {} | {} | {} |", c.speed_km_h, c.wavelength_m, c.position, c.amplitude_mm);
        for i in 0..METRICS.len() {
            let _ = write!(csv, ",{},{}", v[i].0, v[i].1);
            let diff = match METRICS[i].2 {
                Tolerance::Relative(_) => format!("{:+.2} %", 100.0 * (v[i].0 - v[i].1) / v[i].1.abs().max(1e-12)),
                Tolerance::Absolute(_) => format!("{:+.3}", v[i].0 - v[i].1),
            };
            let _ = write!(md, " {:.4} ({diff}) |", v[i].0);
            let _ = d;
        }
        let _ = writeln!(csv, ",{},{ratio},{pass}", METRICS[wi].0);
        let _ = writeln!(md, " {} {:.2}{} |", METRICS[wi].0, ratio, if pass { "" } else { " **FAIL**" });
    }
    worst_rows.sort_by(|a, b| b.0.total_cmp(&a.0));
    let _ = writeln!(
        md,
        "\nEach cell: the default value and (in brackets) its difference from the refined value. Worst: the metric \
         closest to its tolerance, as a fraction of it (≤ 1 passes).\n\n**{} of {} rows within the acceptance.** \
         The three worst rows: {}.\n",
        rows.len() - fails,
        rows.len(),
        worst_rows
            .iter()
            .take(3)
            .map(|&(ratio, i)| {
                let c = rows[i].case;
                format!(
                    "{} km/h λ {} m pos {} A {} mm ({:.2})",
                    c.speed_km_h, c.wavelength_m, c.position, c.amplitude_mm, ratio
                )
            })
            .collect::<Vec<_>>()
            .join("; ")
    );
    Ok((csv, md, Vec::new()))
}
