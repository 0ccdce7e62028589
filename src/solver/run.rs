//! The simulation driver: static equilibrium without and with the train, then the dynamic run
//! with Zhai's integrator, collecting the maxima the design criteria need. Observers see every
//! step (recorders, progress, early stop) through a generic parameter — no dynamic dispatch in
//! the time-step loop.

use std::ops::ControlFlow;
use std::time::Instant;

use super::fe_track::{explicit_limit, FeConfig, FeTrack};
use super::integrator::{SecondOrderSystem, Zhai, ZhaiParams};
use super::stability::stability;
use super::statics::solve_static;
use super::system::{Config, Model, System};
use crate::error::{ParamError, SimError};
use crate::model::Settlement;

/// One simulation case.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Train speed (m/s), > 0.
    pub speed_m_s: f64,
    /// Subgrade settlement.
    pub settlement: Settlement,
    /// Track layers carry their self-weight (default true). False gives the conventional model
    /// of paper Fig. 1a: no track self-weight and, as in VICT, linear CA mortar and subgrade
    /// springs, except that in the settled zone the subgrade acts only once the base reaches
    /// the settled surface (so the track settles only when the train arrives).
    pub self_weight: bool,
    /// Rigid track: rail fixed, settlement applied directly as the rail surface profile.
    pub rigid_track: bool,
    /// Rail surface irregularity / local defects (positive = dip), applied at the wheels.
    pub rail_profile: Option<std::sync::Arc<crate::model::RailProfile>>,
    /// Time step (s); `None` chooses `solver.dt_safety_factor` × the stability limit, capped at
    /// `solver.max_dt_s`.
    pub dt_s: Option<f64>,
}

impl Scenario {
    /// A flexible-track scenario with self-weight and an automatic time step.
    pub fn new(speed_m_s: f64, settlement: Settlement) -> Self {
        Self { speed_m_s, settlement, self_weight: true, rigid_track: false, rail_profile: None, dt_s: None }
    }
}

/// Running maxima of one dynamic run (SI units; track values `None` on rigid track).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Maxima {
    /// max |car body vertical acceleration| at the centre (m/s²).
    pub car_accel_centre_m_s2: f64,
    /// max |car body vertical acceleration| above either bogie centre (m/s²).
    pub car_accel_bogie_m_s2: f64,
    /// Largest wheel–rail force over all wheels (N).
    pub wheel_force_max_n: f64,
    /// Smallest wheel–rail force over all wheels (N).
    pub wheel_force_min_n: f64,
    /// Largest fastener compression (N).
    pub fastener_compression_max_n: f64,
    /// Largest fastener tension, as a positive magnitude (N).
    pub fastener_tension_max_n: f64,
    /// Largest CA mortar pressure (Pa).
    pub ca_pressure_max_pa: f64,
    /// Largest gap between base and settled subgrade (m).
    pub base_gap_max_m: f64,
}

impl Maxima {
    fn empty() -> Self {
        Self {
            car_accel_centre_m_s2: 0.0,
            car_accel_bogie_m_s2: 0.0,
            wheel_force_max_n: f64::NEG_INFINITY,
            wheel_force_min_n: f64::INFINITY,
            fastener_compression_max_n: 0.0,
            fastener_tension_max_n: 0.0,
            ca_pressure_max_pa: 0.0,
            base_gap_max_m: 0.0,
        }
    }

    /// Take one counted step into the maxima.
    fn add(&mut self, ac: f64, ab: [f64; 2], p: &[f64; 4], track: Option<&TrackMaxima>) {
        self.car_accel_centre_m_s2 = self.car_accel_centre_m_s2.max(ac.abs());
        self.car_accel_bogie_m_s2 = self.car_accel_bogie_m_s2.max(ab[0].abs()).max(ab[1].abs());
        for &f in p {
            self.wheel_force_max_n = self.wheel_force_max_n.max(f);
            self.wheel_force_min_n = self.wheel_force_min_n.min(f);
        }
        if let Some(tm) = track {
            self.fastener_compression_max_n = self.fastener_compression_max_n.max(tm.fastener_compression_max_n);
            self.fastener_tension_max_n = self.fastener_tension_max_n.max(tm.fastener_tension_max_n);
            self.ca_pressure_max_pa = self.ca_pressure_max_pa.max(tm.ca_pressure_max_pa);
            self.base_gap_max_m = self.base_gap_max_m.max(tm.base_gap_max_m);
        }
    }

    /// Wheel load reduction rate PD = (P0 − P_min)/P0.
    pub fn wheel_load_reduction(&self, p0_n: f64) -> f64 {
        (p0_n - self.wheel_force_min_n) / p0_n
    }
}

/// Track-only quantities of a state (fastener, CA and base–subgrade maxima), outside the
/// rail-end zones.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrackMaxima {
    /// Largest fastener compression (N).
    pub fastener_compression_max_n: f64,
    /// Largest fastener tension, positive (N).
    pub fastener_tension_max_n: f64,
    /// Largest CA mortar pressure (Pa).
    pub ca_pressure_max_pa: f64,
    /// Largest base–subgrade gap (m).
    pub base_gap_max_m: f64,
}

/// Spring quantities of a track state (either discretisation), by name.
pub(crate) struct TrackFields<'a> {
    pub zr_f: &'a [f64],
    pub zs_f: &'a [f64],
    pub f_f: &'a [f64],
    pub zs_ca: &'a [f64],
    pub zb_ca: &'a [f64],
    pub f_ca: &'a [f64],
    pub zb_sg: &'a [f64],
    pub f_sg: &'a [f64],
    pub z_set_sg: &'a [f64],
}

impl<'a> TrackFields<'a> {
    fn of_system(sys: &'a System) -> Self {
        Self {
            zr_f: &sys.zr_f,
            zs_f: &sys.zs_f,
            f_f: &sys.f_f,
            zs_ca: &sys.zs_ca,
            zb_ca: &sys.zb_ca,
            f_ca: &sys.f_ca,
            zb_sg: &sys.zb_sg,
            f_sg: &sys.f_sg,
            z_set_sg: &sys.z_set_sg,
        }
    }

    fn of_fe(t: &'a FeTrack) -> Self {
        Self {
            zr_f: &t.zr_f,
            zs_f: &t.zs_f,
            f_f: &t.f_f,
            zs_ca: &t.zs_ca,
            zb_ca: &t.zb_ca,
            f_ca: &t.f_ca,
            zb_sg: &t.zb_sg,
            f_sg: &t.f_sg,
            z_set_sg: &t.z_set_sg,
        }
    }
}

/// Fasteners, CA springs and subgrade springs outside the rail-end zones
/// (`solver.end_zone_m`): the ones the track maxima look at.
pub fn track_windows(model: &Model) -> [std::ops::Range<usize>; 3] {
    let l = &model.layout;
    let (lo, hi) = (model.solver.end_zone_m, l.rail_length_m - model.solver.end_zone_m);
    // Empty (never reversed) when the end zones cover the rail; `car_path` refuses that.
    let range = |xs: &[f64]| {
        let a = xs.partition_point(|&x| x < lo);
        a..xs.partition_point(|&x| x <= hi).max(a)
    };
    [range(&l.fastener_x_m), range(&l.ca_x_m), range(&l.sg_x_m)]
}

fn track_maxima(model: &Model, t: &TrackFields, win: &[std::ops::Range<usize>; 3]) -> TrackMaxima {
    let mut m = TrackMaxima {
        fastener_compression_max_n: 0.0,
        fastener_tension_max_n: 0.0,
        ca_pressure_max_pa: 0.0,
        base_gap_max_m: 0.0,
    };
    for &f in &t.f_f[win[0].clone()] {
        m.fastener_compression_max_n = m.fastener_compression_max_n.max(f);
        m.fastener_tension_max_n = m.fastener_tension_max_n.max(-f);
    }
    let fmax = t.f_ca[win[1].clone()].iter().cloned().fold(0.0, f64::max);
    m.ca_pressure_max_pa = fmax / model.ca_area_m2;
    for j in win[2].clone() {
        m.base_gap_max_m = m.base_gap_max_m.max(t.z_set_sg[j] - t.zb_sg[j]);
    }
    m
}

/// The track at rest on the settled subgrade without the train (the paper's "without train
/// loading"), SI units; compression positive.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticTrack {
    /// Fastener positions (m).
    pub fastener_x_m: Vec<f64>,
    /// Rail displacement at the fasteners (m).
    pub rail_disp_m: Vec<f64>,
    /// Slab displacement under the fasteners (m).
    pub slab_disp_m: Vec<f64>,
    /// Fastener forces (N).
    pub fastener_force_n: Vec<f64>,
    /// CA spring positions (m).
    pub ca_x_m: Vec<f64>,
    /// CA spring forces (N).
    pub ca_force_n: Vec<f64>,
    /// CA pressure (Pa).
    pub ca_pressure_pa: Vec<f64>,
    /// Slab displacement at the CA springs (m).
    pub ca_slab_disp_m: Vec<f64>,
    /// Base displacement at the CA springs (m).
    pub ca_base_disp_m: Vec<f64>,
    /// Subgrade spring positions (m).
    pub sg_x_m: Vec<f64>,
    /// Subgrade spring forces (N).
    pub sg_force_n: Vec<f64>,
    /// Settlement at the springs (m).
    pub sg_settlement_m: Vec<f64>,
    /// Base displacement at the springs (m).
    pub sg_base_disp_m: Vec<f64>,
    /// Gap base–subgrade, max(0, settlement − base displacement) (m).
    pub sg_gap_m: Vec<f64>,
    /// Maxima of the above.
    pub maxima: TrackMaxima,
    /// Static residual (N).
    pub residual_n: f64,
    /// Sum of the subgrade reactions (N).
    pub subgrade_reaction_sum_n: f64,
}

impl StaticTrack {
    fn from_fields(model: &Model, t: &TrackFields, residual_n: f64) -> Self {
        let l = &model.layout;
        let area = model.ca_area_m2;
        Self {
            fastener_x_m: l.fastener_x_m.clone(),
            rail_disp_m: t.zr_f.to_vec(),
            slab_disp_m: t.zs_f.to_vec(),
            fastener_force_n: t.f_f.to_vec(),
            ca_x_m: l.ca_x_m.clone(),
            ca_force_n: t.f_ca.to_vec(),
            ca_pressure_pa: t.f_ca.iter().map(|f| f / area).collect(),
            ca_slab_disp_m: t.zs_ca.to_vec(),
            ca_base_disp_m: t.zb_ca.to_vec(),
            sg_x_m: l.sg_x_m.clone(),
            sg_force_n: t.f_sg.to_vec(),
            sg_settlement_m: t.z_set_sg.to_vec(),
            sg_base_disp_m: t.zb_sg.to_vec(),
            sg_gap_m: t.z_set_sg.iter().zip(t.zb_sg).map(|(z, b)| (z - b).max(0.0)).collect(),
            maxima: track_maxima(model, t, &track_windows(model)),
            residual_n,
            subgrade_reaction_sum_n: t.f_sg.iter().sum(),
        }
    }
}

/// What an observer sees after each time step.
#[derive(Debug)]
pub struct StepView<'a> {
    /// Time (s).
    pub t_s: f64,
    /// Car-body centre position (m).
    pub car_x_m: f64,
    /// Car body vertical acceleration at the centre (m/s²).
    pub car_accel_centre_m_s2: f64,
    /// Car body vertical acceleration above the front and rear bogie centres (m/s²).
    pub car_accel_bogie_m_s2: [f64; 2],
    /// Wheel–rail forces, wheel 1 (leading) to 4 (N).
    pub wheel_force_n: [f64; 4],
    /// Rail displacement under the wheels (m).
    pub rail_disp_wheel_m: [f64; 4],
    /// Car body vertical displacement (m).
    pub car_disp_m: f64,
    /// Fastener forces, compression positive (N); empty on rigid track.
    pub fastener_force_n: &'a [f64],
    /// Maxima so far (only steps after the settle time count).
    pub maxima: &'a Maxima,
    /// Track maxima of this step alone (zero on rigid track).
    pub step_track: TrackMaxima,
    /// Whether this step counts for the maxima (t ≥ settle time).
    pub counted: bool,
}

/// Watches a run step by step; returning `Break` stops the run early (e.g. a limit is already
/// exceeded).
pub trait Observer {
    /// Called once before the first step with the time step (s) and the number of steps
    /// planned, so that a recorder can reserve its memory outside the time-step loop.
    fn on_start(&mut self, _dt_s: f64, _steps: u64) {}
    /// Called after every step.
    fn on_step(&mut self, step: &StepView<'_>) -> ControlFlow<()>;
}

/// Two observers side by side; the run stops when either asks.
impl<A: Observer, B: Observer> Observer for (A, B) {
    fn on_start(&mut self, dt_s: f64, steps: u64) {
        self.0.on_start(dt_s, steps);
        self.1.on_start(dt_s, steps);
    }
    #[inline]
    fn on_step(&mut self, step: &StepView<'_>) -> ControlFlow<()> {
        let a = self.0.on_step(step);
        let b = self.1.on_step(step);
        if a.is_break() || b.is_break() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

/// The observer that does nothing.
impl Observer for () {
    #[inline]
    fn on_step(&mut self, _step: &StepView<'_>) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
}

/// Everything a run produces.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// Maxima during the passage (after the settle time).
    pub maxima: Maxima,
    /// The track at rest without the train (`None` on rigid track).
    pub static_track: Option<StaticTrack>,
    /// Residual of the static state with the train (N).
    pub static_residual_n: f64,
    /// Newton iterations of the two static solves.
    pub static_iterations: [usize; 2],
    /// Nominal static wheel load P0 (N).
    pub static_wheel_load_n: f64,
    /// Time step (s).
    pub dt_s: f64,
    /// Stability limit 2/ω_max (s).
    pub dt_limit_s: f64,
    /// ω_max (rad/s).
    pub omega_max_rad_s: f64,
    /// Steps computed.
    pub steps: u64,
    /// Simulated duration (s).
    pub duration_s: f64,
    /// The observer stopped the run before its end.
    pub stopped_early: bool,
    /// Wall-clock time of the run (s).
    pub run_time_s: f64,
    /// Car-body centre at the start and at the planned end (m).
    pub car_path_m: (f64, f64),
}

fn config_for(sc: &Scenario, vehicle: bool) -> Config {
    Config { flexible_track: !sc.rigid_track, vehicle, self_weight: sc.self_weight }
}

/// The parameter that places a settlement, for messages: `x0` (the start of a cosine trough)
/// or `settlement` (a sampled profile or a uniform settlement).
fn placed_by(sc: &Scenario) -> &'static str {
    if matches!(sc.settlement, Settlement::Cosine(_)) {
        "x0"
    } else {
        "settlement"
    }
}

/// The leading wheel at the start, spelled out: `L m (solver.car_start_m C m +
/// vehicle.half_bogie_spacing_m B m + vehicle.half_wheelbase_m W m)`.
fn leading_wheel_text(model: &Model) -> String {
    let (s, v) = (&model.solver, &model.vehicle);
    format!(
        "{:.3} m (solver.car_start_m {} m + vehicle.half_bogie_spacing_m {} m + vehicle.half_wheelbase_m {} m)",
        s.car_start_m + v.wheel_offsets_m()[0],
        s.car_start_m,
        v.half_bogie_spacing_m,
        v.half_wheelbase_m
    )
}

/// Planned car-body path (start, end) and the rail length the run needs (m): everything is
/// checked except whether the model is long enough (see [`car_path`]). An error names the
/// parameter at fault: `x0` or `wavelength` of a cosine trough (`x0/wavelength` when either
/// may be, see [`car_path`]), `settlement` for a profile, the vehicle's or the solver's field
/// where the train or the run is at fault.
pub fn plan_path(model: &Model, sc: &Scenario) -> Result<(f64, f64, f64), ParamError> {
    let s = &model.solver;
    let offs = model.vehicle.wheel_offsets_m();
    let (front, rear) = (offs[0], offs[3]);
    let start = s.car_start_m;
    let end = match sc.settlement.extent_m() {
        Some((a, b)) => {
            if a < 0.0 {
                return Err(ParamError::new(
                    placed_by(sc),
                    format!("the trough [{a:.3}, {b:.3}] m starts before the rail (x = 0)"),
                ));
            }
            if let Settlement::Cosine(c) = &sc.settlement {
                let spacing = model.layout.sg_tributary_m.max(model.track.fastener.spacing_m);
                if c.wavelength_m < 2.0 * spacing {
                    return Err(ParamError::new(
                        "wavelength",
                        format!(
                            "a {} m trough is shorter than twice the support spacing ({spacing:.3} m): the discrete springs cannot resolve it",
                            c.wavelength_m
                        ),
                    ));
                }
            }
            if a < start + front {
                // The train is at fault when a train of the default length would start clear of
                // the trough; otherwise the trough's place.
                let default = crate::model::VehicleParams::default();
                let field = if a >= start + default.wheel_offsets_m()[0] {
                    if model.vehicle.half_bogie_spacing_m > default.half_bogie_spacing_m {
                        "vehicle.half_bogie_spacing_m"
                    } else {
                        "vehicle.half_wheelbase_m"
                    }
                } else {
                    placed_by(sc)
                };
                return Err(ParamError::new(
                    field,
                    format!(
                        "the trough starts at {a:.3} m, behind or under the train at its start (leading wheel at {}): \
                         the train must reach the trough from level track; move the trough (x0) ahead of the leading \
                         wheel, or shorten the vehicle or start it further back",
                        leading_wheel_text(model)
                    ),
                ));
            }
            b + s.run_out_m - rear
        }
        None => s.end_rear_wheel_without_trough_m - rear,
    };
    if start + rear < s.rail_end_clearance_m {
        return Err(ParamError::new(
            "solver.car_start_m",
            format!(
                "the rear wheel would start at {:.3} m (solver.car_start_m {} m − vehicle.half_bogie_spacing_m {} m − \
                 vehicle.half_wheelbase_m {} m), closer than {} m to the rail end",
                start + rear,
                start,
                model.vehicle.half_bogie_spacing_m,
                model.vehicle.half_wheelbase_m,
                s.rail_end_clearance_m
            ),
        ));
    }
    if end <= start {
        let field =
            if sc.settlement.extent_m().is_none() { "solver.end_rear_wheel_without_trough_m" } else { "settlement" };
        return Err(ParamError::new(
            field,
            format!(
                "the run would end (car centre {end:.3} m, rear wheel at solver.end_rear_wheel_without_trough_m = {} m \
                 without a trough) before it starts (solver.car_start_m = {start:.3} m)",
                s.end_rear_wheel_without_trough_m
            ),
        ));
    }
    Ok((start, end, end + front + s.rail_end_clearance_m))
}

/// Planned car-body path (start, end) in m, validated against the model extent.
pub fn car_path(model: &Model, sc: &Scenario) -> Result<(f64, f64), ParamError> {
    let (start, end, need) = plan_path(model, sc)?;
    let l = model.layout.rail_length_m;
    if let Some((a, b)) = sc.settlement.extent_m().filter(|e| e.1 > l) {
        // A cosine trough that starts on the track and ends beyond it is too long or placed
        // too far along (`x0/wavelength`); one that starts beyond it is misplaced (`x0`).
        let field = match &sc.settlement {
            Settlement::Cosine(_) if a < l => "x0/wavelength",
            _ => placed_by(sc),
        };
        return Err(ParamError::new(
            field,
            format!("the trough [{a:.3}, {b:.3}] m lies outside the modelled track [0, {l:.3}] m"),
        ));
    }
    let ez = model.solver.end_zone_m;
    if 2.0 * ez >= l {
        return Err(ParamError::new(
            "solver.end_zone_m",
            format!(
                "the rail-end zones ({ez} m at each end) cover the whole {l:.3} m rail: no track maxima would be read"
            ),
        ));
    }
    if let Some((a, b)) = sc.settlement.extent_m().filter(|&(a, b)| a < ez || b > l - ez) {
        return Err(ParamError::new(
            "solver.end_zone_m",
            format!(
                "the trough [{a:.3}, {b:.3}] m reaches into the rail-end zones ({ez} m at each end of the \
                 {l:.3} m rail), where the track maxima are not read: lower solver.end_zone_m or move the trough"
            ),
        ));
    }
    if need > l {
        let s = &model.solver;
        if sc.settlement.extent_m().is_none() {
            return Err(ParamError::new(
                "solver.end_rear_wheel_without_trough_m",
                format!(
                    "a run without a trough ends with the rear wheel at {} m, which puts the leading wheel at \
                     {:.3} m, beyond the modelled rail ({l:.3} m less {} m clearance): lower \
                     solver.end_rear_wheel_without_trough_m or lengthen the model (track.layout.base_sections)",
                    s.end_rear_wheel_without_trough_m,
                    need - s.rail_end_clearance_m,
                    s.rail_end_clearance_m
                ),
            ));
        }
        return Err(ParamError::new(
            "settlement",
            format!(
                "the run must continue until the rear wheel is {} m past the trough, which puts the leading \
                 wheel at {:.3} m, beyond the modelled rail ({l:.3} m less {} m clearance); move the trough or \
                 lengthen the model (track.layout.base_sections; about {:.1} m of rail is needed)",
                s.run_out_m,
                need - s.rail_end_clearance_m,
                s.rail_end_clearance_m,
                need
            ),
        ));
    }
    Ok((start, end))
}

/// The model lengthened by whole base sections at its end (the settlement positions stay
/// where they are) just enough for every scenario's run; returns it with the number of
/// sections added. Errors other than the length (a trough behind the train, a trough in the
/// rail-end zones of the model it will run on, …) are returned: every scenario's run is
/// checked with [`car_path`] on the returned model, before any work.
pub fn extend_model_to_fit(model: &Model, scenarios: &[Scenario]) -> Result<(Model, usize), ParamError> {
    let (fitted, added) = lengthen_to_fit(model, scenarios)?;
    for sc in scenarios {
        car_path(&fitted, sc)?;
    }
    Ok((fitted, added))
}

fn lengthen_to_fit(model: &Model, scenarios: &[Scenario]) -> Result<(Model, usize), ParamError> {
    let mut need = 0.0f64;
    for sc in scenarios {
        need = need.max(plan_path(model, sc)?.2);
    }
    let l = model.layout.rail_length_m;
    if need <= l {
        return Ok((model.clone(), 0));
    }
    let section = l / model.layout.n_bases as f64;
    let added = ((need - l) / section).ceil();
    let max = super::config::MAX_ADDED_SECTIONS;
    if !(added <= max as f64) {
        return Err(ParamError::new(
            "settlement",
            format!(
                "the troughs with their run-out need {need:.1} m of rail, {:.0} base sections more than the model's {} \
                 ({l:.1} m); at most {max} sections ({:.1} m of rail) may be added",
                added,
                model.layout.n_bases,
                l + max as f64 * section
            ),
        ));
    }
    let added = added as usize;
    let mut track = model.track.clone();
    track.layout.base_sections += added;
    Ok((Model::new(model.vehicle.clone(), track, model.solver.clone())?, added))
}

impl Model {
    /// Highest circular frequency ω_max (rad/s) and damped stability limit Δt_crit (s) of the
    /// linearised system (vehicle at its start) for flexible or rigid track; computed on first
    /// use and shared by every run of the model.
    pub fn stability(&self, flexible_track: bool) -> (f64, f64) {
        if let (true, Some(fe)) = (flexible_track, self.fe.as_ref()) {
            return *fe.limit.get_or_init(|| explicit_limit(self, fe));
        }
        *self.stability_cache[usize::from(flexible_track)].get_or_init(|| {
            let cfg = Config { flexible_track, vehicle: true, self_weight: true };
            let mut sys = System::new(self, cfg, 1.0, self.solver.car_start_m, Settlement::None);
            let x = vec![0.0; sys.dofs.n];
            let mut a = vec![0.0; sys.dofs.n];
            sys.accelerations(0.0, &x, &x.clone(), &mut a);
            stability(&sys)
        })
    }
}

impl Model {
    /// The time step a run takes when none is asked for (s): `solver.dt_safety_factor` × the
    /// stability limit, at most `solver.max_dt_s`.
    pub fn default_dt(&self, flexible_track: bool) -> f64 {
        (self.solver.dt_safety_factor * self.stability(flexible_track).1).min(self.solver.max_dt_s)
    }

    /// Check a standard's processed criteria against the step of this model's runs (before
    /// any run): the cut-offs below the Nyquist frequency, a uniform record.
    pub fn check_processing(&self, standard: &crate::criteria::Standard, dt_s: Option<f64>) -> Result<(), ParamError> {
        if !standard.needs_history() {
            return Ok(());
        }
        let dt = dt_s.unwrap_or_else(|| self.default_dt(true));
        let sub = if self.fe.is_some() { self.solver.ca_substeps } else { 1 };
        standard.validate_sampling(dt, sub)
    }
}

/// Run one scenario.
pub fn simulate<O: Observer>(model: &Model, sc: &Scenario, observer: &mut O) -> Result<RunResult, SimError> {
    let clock = Instant::now();
    super::config::check_speed_km_h("speed", sc.speed_m_s * 3.6)?;
    sc.settlement.validate()?;
    let (x_start, x_end) = car_path(model, sc)?;
    let (omega, limit) = model.stability(!sc.rigid_track);
    let duration = (x_end - x_start) / sc.speed_m_s;
    if duration <= model.solver.settle_time_s {
        return Err(ParamError::new(
            "solver.settle_time_s",
            format!(
                "the run would last {duration:.4} s, not longer than the settle time solver.settle_time_s = {} s before which no maxima are taken",
                model.solver.settle_time_s
            ),
        )
        .into());
    }
    let dt = match sc.dt_s {
        Some(dt) => {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(ParamError::new("dt", format!("must be a finite time step > 0 s, got {dt}")).into());
            }
            if dt >= limit {
                return Err(SimError::TimeStepTooLarge { dt_s: dt, limit_s: limit, omega_max_rad_s: omega });
            }
            dt
        }
        None => model.default_dt(!sc.rigid_track),
    };
    let steps = (duration / dt).ceil();
    if !(steps <= super::config::MAX_STEPS as f64) {
        // The culprit: the time step asked for, or the solver settings that set it, or the speed.
        let (field, remedy) = match sc.dt_s {
            Some(_) => ("dt", "raise the time step (--dt) or the speed (--speed)"),
            None if dt == model.solver.max_dt_s => ("solver.max_dt_s", "raise solver.max_dt_s or the speed"),
            None if model.solver.dt_safety_factor < 0.1 => {
                ("solver.dt_safety_factor", "raise solver.dt_safety_factor or the speed")
            }
            // The automatic step is the model's stability limit: a very stiff or very light
            // part of the vehicle or track (its highest natural frequency) sets it, or the run
            // is long (a slow train, a long profile).
            None => (
                "speed",
                "the step is the model's stability limit: raise the speed or shorten the run, or check the vehicle \
                 and track files for a very stiff or very light part",
            ),
        };
        return Err(ParamError::new(
            field,
            format!(
                "the run of {duration:.4} s at a time step of {dt:.3e} s would take {steps:.3e} time steps, more than the \
                 limit of {} per run: {remedy}",
                super::config::MAX_STEPS
            ),
        )
        .into());
    }
    if !sc.rigid_track {
        if let Some(fe) = model.fe.as_ref() {
            return simulate_fe(model, fe, sc, observer, (x_start, x_end), dt, (omega, limit), clock);
        }
    }

    // 1. The track alone at rest on the settled subgrade.
    let static_track = if sc.rigid_track {
        None
    } else {
        let mut sys = System::new(model, config_for(sc, false), sc.speed_m_s, x_start, sc.settlement.clone());
        let n0 = sys.dofs.n;
        let sol = solve_static(&mut sys, 0.0, vec![0.0; n0])?;
        Some((StaticTrack::from_fields(model, &TrackFields::of_system(&sys), sol.residual_n), sol))
    };
    // 2. The same with the vehicle standing at its start position: the initial state.
    let mut sys = System::new(model, config_for(sc, true), sc.speed_m_s, x_start, sc.settlement.clone());
    sys.rail_profile = sc.rail_profile.clone();
    let mut x0 = vec![0.0; sys.dofs.n];
    if let Some((_, sol)) = &static_track {
        x0[..sol.x.len()].copy_from_slice(&sol.x);
    }
    let sol = solve_static(&mut sys, 0.0, x0)?;
    let static_iterations = [static_track.as_ref().map_or(0, |(_, s)| s.iterations), sol.iterations];

    // 3. The dynamic run.
    let n_steps = (duration / dt).ceil() as u64;
    let n = sys.dofs.n;
    sys.freeze_sections_ahead(model.solver.freeze_ahead_m);
    let mut zhai = Zhai::new(&mut sys, ZhaiParams::default(), dt, 0.0, sol.x.clone(), vec![0.0; n]);
    let o = sys.dofs.vehicle;
    let lc = model.vehicle.half_bogie_spacing_m;
    let settle = model.solver.settle_time_s;
    let mut mx = Maxima::empty();
    // No physical passage comes near 20 static wheel loads: beyond it the run has diverged.
    let blow_up_n = 20.0 * model.static_wheel_load_n();
    let mut stopped = false;
    let flexible = !sc.rigid_track;
    let win = track_windows(model);
    observer.on_start(dt, n_steps);
    for _ in 0..n_steps {
        zhai.step(&mut sys);
        let t = zhai.t;
        let ac = zhai.a[o];
        let ab = zhai.a[o + 1];
        let af = ac + lc * ab;
        let ar = ac - lc * ab;
        let counted = t >= settle;
        let pmax = sys.p.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        check_step(t, pmax, ac, blow_up_n)?;
        let tm =
            if flexible { track_maxima(model, &TrackFields::of_system(&sys), &win) } else { TrackMaxima::default() };
        if counted {
            mx.add(ac, [af, ar], &sys.p, flexible.then_some(&tm));
        }
        let view = StepView {
            t_s: t,
            car_x_m: sys.car_position_m(t),
            car_accel_centre_m_s2: ac,
            car_accel_bogie_m_s2: [af, ar],
            wheel_force_n: sys.p,
            rail_disp_wheel_m: sys.zrw,
            car_disp_m: zhai.x[o],
            fastener_force_n: &sys.f_f,
            maxima: &mx,
            step_track: tm,
            counted,
        };
        if observer.on_step(&view).is_break() {
            stopped = true;
            break;
        }
    }
    check_run(zhai.t, &mx, flexible, blow_up_n)?;
    Ok(RunResult {
        maxima: mx,
        static_iterations,
        static_residual_n: sol.residual_n,
        static_track: static_track.map(|(t, _)| t),
        static_wheel_load_n: model.static_wheel_load_n(),
        dt_s: dt,
        dt_limit_s: limit,
        omega_max_rad_s: omega,
        steps: zhai.steps,
        duration_s: zhai.t,
        stopped_early: stopped,
        run_time_s: clock.elapsed().as_secs_f64(),
        car_path_m: (x_start, x_end),
    })
}

/// What a diverged run may mean, and the settings that set the time step.
const ADVICE: &str = ": either the time step is too long for the model's stiffest part (reduce it: `simulate --dt`, \
     or solver.max_dt_s or solver.dt_safety_factor in the solver file), or the input asks for an impact beyond the \
     model (a wheel landing after it lost contact: check the excitation)";

/// A step whose wheel force exceeds 20 static wheel loads, or is not finite, has diverged.
fn check_step(t: f64, pmax: f64, ac: f64, blow_up_n: f64) -> Result<(), SimError> {
    if pmax.is_finite() && pmax < blow_up_n && ac.is_finite() {
        return Ok(());
    }
    Err(SimError::Unstable {
        time_s: t,
        what: format!(
            "wheel-rail force {pmax:.3e} N (more than 20 static wheel loads), car body acceleration {ac:.3e} m/s²{ADVICE}"
        ),
    })
}

/// The maxima of a finished run are finite and below the blow-up bound.
fn check_run(t: f64, mx: &Maxima, flexible: bool, blow_up_n: f64) -> Result<(), SimError> {
    let track_ok = !flexible || (mx.fastener_compression_max_n < blow_up_n && mx.fastener_tension_max_n < blow_up_n);
    if track_ok && mx.car_accel_bogie_m_s2.is_finite() && mx.ca_pressure_max_pa.is_finite() {
        return Ok(());
    }
    Err(SimError::Unstable {
        time_s: t,
        what: format!(
            "track forces diverged (fastener compression {:.3e} N and tension {:.3e} N, against 20 static wheel loads \
             {blow_up_n:.3e} N; car body acceleration {:.3e} m/s², CA pressure {:.3e} Pa){ADVICE}",
            mx.fastener_compression_max_n, mx.fastener_tension_max_n, mx.car_accel_bogie_m_s2, mx.ca_pressure_max_pa
        ),
    })
}

/// The run on the finite-element track (see [`super::fe_track`]).
#[allow(clippy::too_many_arguments)]
fn simulate_fe<O: Observer>(
    model: &Model,
    fe: &super::fe::FeData,
    sc: &Scenario,
    observer: &mut O,
    (x_start, x_end): (f64, f64),
    dt: f64,
    (omega, limit): (f64, f64),
    clock: Instant,
) -> Result<RunResult, SimError> {
    let duration = (x_end - x_start) / sc.speed_m_s;
    // 1. The track alone at rest on the settled subgrade.
    let cfg0 = FeConfig { self_weight: sc.self_weight, vehicle: false };
    let mut tr0 = FeTrack::new(model, fe, cfg0, sc.speed_m_s, x_start, &sc.settlement);
    let info0 = tr0.solve_static()?;
    let static_track = StaticTrack::from_fields(model, &TrackFields::of_fe(&tr0), info0.residual_n);
    // 2. The same with the vehicle standing at its start: the initial state.
    let cfg = FeConfig { self_weight: sc.self_weight, vehicle: true };
    let mut tr = FeTrack::new(model, fe, cfg, sc.speed_m_s, x_start, &sc.settlement);
    tr.rail_profile = sc.rail_profile.clone();
    tr.warm_start_from(&tr0);
    drop(tr0);
    let info = tr.solve_static()?;
    // 3. The dynamic run.
    let sub = model.solver.ca_substeps;
    tr.start_dynamics(dt, sub, model.solver.freeze_ahead_m)?;
    let n_ticks = (duration / dt).ceil() as u64 * sub as u64;
    let settle = model.solver.settle_time_s;
    let blow_up_n = 20.0 * model.static_wheel_load_n();
    let win = track_windows(model);
    let mut mx = Maxima::empty();
    let mut stopped = false;
    observer.on_start(dt / sub as f64, n_ticks);
    while tr.ticks() < n_ticks {
        tr.step();
        let t = tr.t;
        let (ac, ab) = tr.car_accelerations();
        let pmax = tr.p.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        check_step(t, pmax, ac, blow_up_n)?;
        let counted = t >= settle;
        let tm = track_maxima(model, &TrackFields::of_fe(&tr), &win);
        if counted {
            mx.add(ac, ab, &tr.p, Some(&tm));
        }
        let view = StepView {
            t_s: t,
            car_x_m: tr.car_x0_m + tr.speed_m_s * t,
            car_accel_centre_m_s2: ac,
            car_accel_bogie_m_s2: ab,
            wheel_force_n: tr.p,
            rail_disp_wheel_m: tr.zrw,
            car_disp_m: tr.xv[0],
            fastener_force_n: &tr.f_f,
            maxima: &mx,
            step_track: tm,
            counted,
        };
        if observer.on_step(&view).is_break() {
            stopped = true;
            break;
        }
    }
    check_run(tr.t, &mx, true, blow_up_n)?;
    Ok(RunResult {
        maxima: mx,
        static_iterations: [info0.iterations, info.iterations],
        static_residual_n: info.residual_n,
        static_track: Some(static_track),
        static_wheel_load_n: model.static_wheel_load_n(),
        dt_s: dt,
        dt_limit_s: limit,
        omega_max_rad_s: omega,
        steps: tr.steps,
        duration_s: tr.t,
        stopped_early: stopped,
        run_time_s: clock.elapsed().as_secs_f64(),
        car_path_m: (x_start, x_end),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{CosineTrough, VehicleParams};
    use crate::solver::SolverParams;

    fn cosine(start_m: f64, wavelength_m: f64) -> Scenario {
        Scenario::new(80.0, Settlement::Cosine(CosineTrough { start_m, wavelength_m, amplitude_m: 0.005 }))
    }

    /// A run that does not fit names its culprit: the trough's place or length, the solver's
    /// end of a run without a trough, the vehicle's length — not `settlement`.
    #[test]
    fn a_run_that_does_not_fit_names_its_culprit() {
        let m = Model::default_model();
        let field = |m: &Model, sc: &Scenario| car_path(m, sc).unwrap_err().field;
        assert_eq!(field(&m, &cosine(45.288, 1e9)), "x0/wavelength");
        assert_eq!(field(&m, &cosine(110.0, 20.0)), "x0/wavelength");
        assert_eq!(field(&m, &cosine(200.0, 20.0)), "x0");
        assert_eq!(field(&m, &cosine(30.0, 20.0)), "x0");
        assert_eq!(field(&m, &cosine(45.288, 0.5)), "wavelength");
        let flat = Scenario::new(80.0, Settlement::None);
        for end in [1e6, -5.0] {
            let solver = SolverParams { end_rear_wheel_without_trough_m: end, ..SolverParams::default() };
            let m = Model::new(m.vehicle.clone(), m.track.clone(), solver).unwrap();
            assert_eq!(field(&m, &flat), "solver.end_rear_wheel_without_trough_m", "{end}");
        }
        let vehicle = VehicleParams { half_bogie_spacing_m: 20.0, ..VehicleParams::default() };
        let solver = SolverParams { car_start_m: 60.0, ..SolverParams::default() };
        let m = Model::new(vehicle, m.track.clone(), solver).unwrap();
        let e = plan_path(&m, &cosine(45.288, 20.0)).unwrap_err();
        assert!(e.message.contains("behind or under the train"), "{e}");
        // Behind the car's start: the trough's place, the vehicle's length mentioned.
        assert_eq!(e.field, "x0");
        assert!(e.message.contains("vehicle.half_bogie_spacing_m 20 m"), "{e}");
        let m = Model::new(
            VehicleParams { half_bogie_spacing_m: 20.0, ..VehicleParams::default() },
            m.track.clone(),
            SolverParams::default(),
        )
        .unwrap();
        assert_eq!(plan_path(&m, &cosine(45.288, 20.0)).unwrap_err().field, "vehicle.half_bogie_spacing_m");
    }
}
