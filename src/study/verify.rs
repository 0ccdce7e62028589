//! The paper's verification cases (§2.2): (1) a dipped welded joint at 100 km/h with and
//! without self-weight (Fig. 2), (2) the static response to a 30 m / 45 mm settlement (Fig. 3),
//! (3) 350 km/h over a 20 m / 20 mm trough with the German low-interference irregularity
//! (Table 1).

use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::sync::Arc;

use rayon::prelude::*;

use super::{header, median_odd, run, table1_run, trough, CsvText, Rendered, TABLE1_SEEDS};
use crate::error::{ChartError, SimError};
use crate::model::{RailProfile, Settlement};
use crate::output::kmh_to_m_s;
use crate::report::charts::{self, Series};
use crate::solver::{simulate, Model, Observer, RunResult, Scenario, StepView};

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

/// Case (1): a dipped welded joint (2α = 0.005 rad, 0.5 m each side, at x = 60 m), 100 km/h.
#[derive(Debug, Clone, PartialEq)]
pub struct DippedJoint {
    /// Peak wheel–rail force with self-weight (N).
    pub peak_wheel_force_self_weight_n: f64,
    /// Peak wheel–rail force without self-weight (N).
    pub peak_wheel_force_no_self_weight_n: f64,
    /// Fastener force with minus without self-weight at the peak, mean over the fasteners
    /// within ±10 m of the joint (N).
    pub fastener_force_difference_mean_n: f64,
    /// Smallest such difference (N).
    pub fastener_force_difference_min_n: f64,
    /// Largest such difference (N).
    pub fastener_force_difference_max_n: f64,
    /// Rail weight per fastener bay (N), what the difference should be.
    pub rail_weight_per_bay_n: f64,
}

/// Case (2): the track at rest on a 30 m / 45 mm settlement at position 1, without the train.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticSettlement {
    /// Largest rail displacement (mm, positive downward).
    pub rail_disp_max_mm: f64,
    /// Largest fastener compression (kN).
    pub fastener_compression_max_kn: f64,
    /// Where it is (m).
    pub fastener_compression_max_x_m: f64,
    /// Its distance from the nearest slab end (m).
    pub fastener_compression_max_from_slab_end_m: f64,
    /// Largest fastener tension, positive (kN).
    pub fastener_tension_max_kn: f64,
    /// Where it is (m).
    pub fastener_tension_max_x_m: f64,
    /// Its distance from the nearest slab end (m).
    pub fastener_tension_max_from_slab_end_m: f64,
    /// Largest base–subgrade gap (mm).
    pub base_gap_max_mm: f64,
    /// Start of the trough (m).
    pub trough_start_m: f64,
    /// Fastener positions (m).
    pub fastener_x_m: Vec<f64>,
    /// Rail displacement at each fastener (mm, positive downward).
    pub rail_disp_mm: Vec<f64>,
    /// Fastener forces (kN, + compression, − tension).
    pub fastener_force_kn: Vec<f64>,
}

/// One row of case (3), the paper's Table 1: five irregularity samples (seeds 1–5) per band.
#[derive(Debug, Clone, PartialEq)]
pub struct Table1Row {
    /// The quantity, with its unit.
    pub quantity: &'static str,
    /// Median over the samples, wavelength band 1–120 m.
    pub median: f64,
    /// Worst sample, band 1–120 m.
    pub worst: f64,
    /// Median, band 2–120 m.
    pub median_2_120: f64,
    /// The paper's model.
    pub paper: f64,
    /// The paper's FEM reference [11], as printed.
    pub paper_fem: &'static str,
}

/// The three verification cases.
#[derive(Debug, Clone, PartialEq)]
pub struct Verify {
    /// Case (1).
    pub dipped_joint: DippedJoint,
    /// Case (2).
    pub static_settlement: StaticSettlement,
    /// Case (3).
    pub table_1: Vec<Table1Row>,
}

/// Run the three cases (the samples of case (3) in parallel; the results do not depend on the
/// thread count).
pub fn run_study(model: &Model) -> Result<Verify, SimError> {
    model.stability(true);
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
    let dipped_joint = DippedJoint {
        peak_wheel_force_self_weight_n: pw,
        peak_wheel_force_no_self_weight_n: pn,
        fastener_force_difference_mean_n: mean,
        fastener_force_difference_min_n: dmin,
        fastener_force_difference_max_n: dmax,
        rail_weight_per_bay_n: bay,
    };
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
        l.slab_start_m.iter().map(|&s| (x - s).abs().min((x - s - l.slab_length_m).abs())).fold(f64::MAX, f64::min)
    };
    let static_settlement = StaticSettlement {
        rail_disp_max_mm: zr * 1e3,
        fastener_compression_max_kn: fmax / 1e3,
        fastener_compression_max_x_m: st.fastener_x_m[imax],
        fastener_compression_max_from_slab_end_m: near_joint(imax),
        fastener_tension_max_kn: -fmin / 1e3,
        fastener_tension_max_x_m: st.fastener_x_m[imin],
        fastener_tension_max_from_slab_end_m: near_joint(imin),
        base_gap_max_mm: st.maxima.base_gap_max_m * 1e3,
        trough_start_m: model.layout.trough_start_for_position(1)?,
        fastener_x_m: st.fastener_x_m.clone(),
        rail_disp_mm: st.rail_disp_m.iter().map(|z| z * 1e3).collect(),
        fastener_force_kn: st.fastener_force_n.iter().map(|f| f / 1e3).collect(),
    };
    // (3) 350 km/h, 20 m / 20 mm, German low-interference irregularity (Table 1), 5 seeds.
    let sample = |band: (f64, f64)| -> Result<Vec<RunResult>, SimError> {
        TABLE1_SEEDS.into_par_iter().map(|seed| table1_run(model, seed, band)).collect()
    };
    let (runs, runs2) = (sample((1.0, 120.0))?, sample((2.0, 120.0))?);
    let stat = |rs: &[RunResult], f: &dyn Fn(&RunResult) -> f64| {
        let v: Vec<f64> = rs.iter().map(f).collect();
        (median_odd(v.clone()), v.iter().copied().fold(f64::NEG_INFINITY, f64::max))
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
    let table_1 = rows
        .into_iter()
        .map(|(quantity, f, paper, paper_fem)| {
            let (median, worst) = stat(&runs, &f);
            let (median_2_120, _) = stat(&runs2, &f);
            Table1Row { quantity, median, worst, median_2_120, paper, paper_fem }
        })
        .collect();
    Ok(Verify { dipped_joint, static_settlement, table_1 })
}

/// `study.csv`, the markdown and the charts (paper Fig. 3a, 3b) of the three cases.
pub fn render(model: &Model, v: &Verify) -> Result<Rendered, ChartError> {
    let mut md = header("verification cases (paper §2.2)", model);
    let mut csv = CsvText::new(&["case", "quantity", "ours", "paper", "unit"]);
    let dj = &v.dipped_joint;
    let (pw, pn) = (dj.peak_wheel_force_self_weight_n, dj.peak_wheel_force_no_self_weight_n);
    let (mean, dmin, dmax, bay) = (
        dj.fastener_force_difference_mean_n,
        dj.fastener_force_difference_min_n,
        dj.fastener_force_difference_max_n,
        dj.rail_weight_per_bay_n,
    );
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
    csv.row(["dipped joint", "peak wheel force with self-weight", &format!("{:.3}", pw / 1e3), "", "kN"]);
    csv.row(["dipped joint", "peak wheel force without self-weight", &format!("{:.3}", pn / 1e3), "", "kN"]);
    csv.row(["dipped joint", "mean fastener force difference", &format!("{mean:.2}"), "370", "N"]);
    let s = &v.static_settlement;
    let _ = writeln!(
        md,
        "## (2) Static response to a 30 m / 45 mm settlement without the train (paper Fig. 3)\n\n\
         | quantity | ours | paper |\n|---|---:|---|\n\
         | max rail displacement (mm) | {:.2} | FEM agreement within 5 % (values only in the figure) |\n\
         | max fastener compression (kN) | {:.2} at x = {:.3} m ({:.3} m from a slab end) | rises rapidly at the slab joints |\n\
         | max fastener tension (kN) | {:.2} at x = {:.3} m ({:.3} m from a slab end) | |\n\
         | max base–subgrade gap (mm) | {:.2} | |\n",
        s.rail_disp_max_mm,
        s.fastener_compression_max_kn,
        s.fastener_compression_max_x_m,
        s.fastener_compression_max_from_slab_end_m,
        s.fastener_tension_max_kn,
        s.fastener_tension_max_x_m,
        s.fastener_tension_max_from_slab_end_m,
        s.base_gap_max_mm
    );
    let _ = writeln!(
        md,
        "The extreme fastener forces sit on the first or last fastener of a slab (0.28 m from its end): the force jumps at the slab joints as in the paper's Fig. 3b. \
         The rail follows the 45 mm trough to within the stiff base's bridging.\n"
    );
    let forces: Vec<(f64, f64)> = s.fastener_x_m.iter().zip(&s.fastener_force_kn).map(|(x, f)| (*x, *f)).collect();
    let rail: Vec<(f64, f64)> = s.fastener_x_m.iter().zip(&s.rail_disp_mm).map(|(x, z)| (*x, *z)).collect();
    let x0 = s.trough_start_m;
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
        .map_err(ChartError)?,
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
        .map_err(ChartError)?,
    ];
    csv.row(["static 30m/45mm", "max rail displacement", &format!("{:.3}", s.rail_disp_max_mm), "", "mm"]);
    csv.row([
        "static 30m/45mm",
        "max fastener compression",
        &format!("{:.3}", s.fastener_compression_max_kn),
        "",
        "kN",
    ]);
    csv.row(["static 30m/45mm", "max fastener tension", &format!("{:.3}", s.fastener_tension_max_kn), "", "kN"]);
    let _ = writeln!(
        md,
        "## (3) 350 km/h, λ = 20 m, A = 20 mm (position 1), German low-interference irregularity (paper Table 1)\n\n\
         Five irregularity samples (seeds 1–5) per band; median and worst.\n\n\
         | quantity | ours 1–120 m, median | ours 1–120 m, worst | ours 2–120 m, median | paper's model | paper's FEM ref. [11] |\n|---|---:|---:|---:|---:|---:|"
    );
    let mut excess = Vec::new();
    let mut band_change = Vec::new();
    for (i, r) in v.table_1.iter().enumerate() {
        let (name, paper, fem) = (r.quantity, r.paper, r.paper_fem);
        let (med, worst, med2) = (r.median, r.worst, r.median_2_120);
        let _ = writeln!(md, "| {name} | {med:.3} | {worst:.3} | {med2:.3} | {paper} | {fem} |");
        csv.row([
            "table 1",
            &name.to_string(),
            &format!("{med:.4}"),
            &paper.to_string(),
            "median of 5 seeds (1-120 m)",
        ]);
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
    Ok(Rendered { csv: csv.finish(), md, charts: charts_out })
}
