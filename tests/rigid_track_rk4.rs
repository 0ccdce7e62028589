//! Rigid-track cross-check of the 10-DOF half vehicle against an independent integration.
//!
//! Reference: an independent fixed-step classical 4th-order Runge–Kutta integration
//! (first-order form, 20 states) of the 10-DOF half-vehicle equations written out in
//! this file (`rhs` below), with step 1e-5 s. Its convergence is checked by running it
//! again at half that step (5e-6 s) and asserting that the two RK4 answers agree to
//! 0.05 %. The library's run (Zhai's explicit two-step method, automatic time step,
//! `rigid_track = true`) must agree with the 1e-5 s RK4 answer to 0.5 % on: max and min
//! wheel–rail force, max |car body acceleration| at the centre, and max |car body
//! acceleration| above either bogie centre.
//!
//! Physics of the reference (displacements positive DOWNWARD, g = 9.81 m/s²):
//! * the rail is rigid; its surface profile is the cosine trough
//!   z(x) = (A/2)(1 − cos(2π(x − x0)/λ)) on [x0, x0 + λ], 0 elsewhere;
//! * Hertz contact P = (δ/G)^{3/2} for δ = Zw − z(x_w) > 0, else 0,
//!   G = 4.57e-8 R^{-0.149};
//! * linear primary (bogie at ±Lt ↔ wheel) and secondary (car body at ±Lc ↔ bogie
//!   centre) spring–damper pairs; gravity on every mass;
//! * pitch convention here: a point at forward offset s of a body moves by Z + s β;
//! * car centre x_c(t) = 25 + V t; wheels at x_c + (Lc + Lt, Lc − Lt, −Lc + Lt, −Lc − Lt);
//! * initial state: static equilibrium on the flat rail, velocities zero;
//! * the run ends when the car centre reaches x0 + λ + 12 + Lc + Lt (rear wheel 12 m past
//!   the trough); maxima only for t ≥ 0.05 s, sampled after every step.

use slabsettle::model::{CosineTrough, Settlement};
use slabsettle::solver::{simulate, Model, Scenario};

// ---- Parameters of the reference (default half vehicle, SI) ----
const G_ACC: f64 = 9.81;
const MC: f64 = 21_931.25;
const JC: f64 = 0.827e6;
const MT: f64 = 1_200.0;
const JT: f64 = 657.0;
const MW: f64 = 925.0;
const KP: f64 = 1.176e6;
const CP: f64 = 1.96e4;
const KS: f64 = 0.19e6;
const CS: f64 = 4.0e4;
const LC: f64 = 8.75;
const LT: f64 = 1.25;
const R_WHEEL: f64 = 0.43;
const X_CAR_START: f64 = 25.0;
const RUN_OUT: f64 = 12.0;
const SETTLE_T: f64 = 0.05;

// State layout: positions q[0..10], velocities q[10..20].
// 0 Zc, 1 βc, 2 Zt1, 3 βt1, 4 Zt2, 5 βt2, 6..10 Zw1..Zw4.
const N: usize = 10;
const NS: usize = 2 * N;

/// Offsets of the two bogie centres from the car centre (front, rear).
const BOGIE_OFF: [f64; 2] = [LC, -LC];
/// Offsets of each wheel from its bogie centre, and the bogie it belongs to.
const WHEEL_OFF: [f64; 4] = [LT, -LT, LT, -LT];
const WHEEL_BOGIE: [usize; 4] = [0, 0, 1, 1];

#[derive(Clone, Copy)]
struct Trough {
    x0: f64,
    lambda: f64,
    amp: f64,
}

impl Trough {
    fn z(&self, x: f64) -> f64 {
        let s = x - self.x0;
        if s < 0.0 || s > self.lambda {
            0.0
        } else {
            0.5 * self.amp * (1.0 - (2.0 * std::f64::consts::PI * s / self.lambda).cos())
        }
    }
}

fn hertz_g() -> f64 {
    4.57e-8 * R_WHEEL.powf(-0.149)
}

fn hertz(delta: f64, g: f64) -> f64 {
    if delta > 0.0 {
        (delta / g).powf(1.5)
    } else {
        0.0
    }
}

struct Ctx {
    v: f64,
    trough: Trough,
    g_hertz: f64,
}

impl Ctx {
    fn wheel_x(&self, t: f64, j: usize) -> f64 {
        let xc = X_CAR_START + self.v * t;
        xc + BOGIE_OFF[WHEEL_BOGIE[j]] + WHEEL_OFF[j]
    }

    /// Wheel–rail forces at (t, q).
    fn contact(&self, t: f64, q: &[f64; NS]) -> [f64; 4] {
        let mut p = [0.0; 4];
        for j in 0..4 {
            let delta = q[6 + j] - self.trough.z(self.wheel_x(t, j));
            p[j] = hertz(delta, self.g_hertz);
        }
        p
    }

    /// dq/dt of the first-order system.
    fn rhs(&self, t: f64, q: &[f64; NS]) -> [f64; NS] {
        let (x, v) = (&q[..N], &q[N..]);
        let mut acc = [0.0; N];
        let mut f = [0.0; N]; // generalised forces
                              // gravity
        f[0] += MC * G_ACC;
        f[2] += MT * G_ACC;
        f[4] += MT * G_ACC;
        for j in 0..4 {
            f[6 + j] += MW * G_ACC;
        }
        // secondary suspension: car body at offset s_b ↔ bogie b centre
        for b in 0..2 {
            let s = BOGIE_OFF[b];
            let (iz, _ib) = (2 + 2 * b, 3 + 2 * b);
            let d = x[0] + s * x[1] - x[iz];
            let dd = v[0] + s * v[1] - v[iz];
            let fs = KS * d + CS * dd; // compression force
            f[0] -= fs;
            f[1] -= s * fs;
            f[iz] += fs;
        }
        // primary suspension: bogie at offset r_j ↔ wheel j
        for j in 0..4 {
            let b = WHEEL_BOGIE[j];
            let r = WHEEL_OFF[j];
            let (iz, ib, iw) = (2 + 2 * b, 3 + 2 * b, 6 + j);
            let d = x[iz] + r * x[ib] - x[iw];
            let dd = v[iz] + r * v[ib] - v[iw];
            let fp = KP * d + CP * dd;
            f[iz] -= fp;
            f[ib] -= r * fp;
            f[iw] += fp;
        }
        // wheel–rail contact
        let p = self.contact(t, q);
        for j in 0..4 {
            f[6 + j] -= p[j];
        }
        let mass = [MC, JC, MT, JT, MT, JT, MW, MW, MW, MW];
        for i in 0..N {
            acc[i] = f[i] / mass[i];
        }
        let mut out = [0.0; NS];
        out[..N].copy_from_slice(v);
        out[N..].copy_from_slice(&acc);
        out
    }
}

#[derive(Debug, Clone, Copy)]
struct RefMaxima {
    p_max: f64,
    p_min: f64,
    acc_centre: f64,
    acc_bogie: f64,
}

/// Static equilibrium on the flat rail (statically determinate by symmetry).
fn static_state(g_hertz: f64) -> [f64; NS] {
    let p0 = (MC / 4.0 + MT / 2.0 + MW) * G_ACC;
    let zw = g_hertz * p0.powf(2.0 / 3.0);
    let zt = zw + (MC / 4.0 + MT / 2.0) * G_ACC / KP;
    let zc = zt + (MC / 2.0) * G_ACC / KS;
    let mut q = [0.0; NS];
    q[0] = zc;
    q[2] = zt;
    q[4] = zt;
    for j in 0..4 {
        q[6 + j] = zw;
    }
    q
}

fn rk4_reference(speed: f64, trough: Trough, dt: f64) -> RefMaxima {
    let ctx = Ctx { v: speed, trough, g_hertz: hertz_g() };
    let mut q = static_state(ctx.g_hertz);
    // static check: the initial accelerations must vanish
    let d0 = ctx.rhs(0.0, &q);
    for i in N..NS {
        assert!(d0[i].abs() < 1e-9, "static state not in equilibrium: dof {} acc {}", i - N, d0[i]);
    }
    let x_end = trough.x0 + trough.lambda + RUN_OUT + LC + LT;
    let duration = (x_end - X_CAR_START) / speed;
    let n_steps = (duration / dt).ceil() as u64;
    let mut mx = RefMaxima { p_max: f64::NEG_INFINITY, p_min: f64::INFINITY, acc_centre: 0.0, acc_bogie: 0.0 };
    let mut t = 0.0;
    let mut k1 = d0;
    let add = |a: &[f64; NS], k: &[f64; NS], h: f64| {
        let mut o = [0.0; NS];
        for i in 0..NS {
            o[i] = a[i] + h * k[i];
        }
        o
    };
    for n in 0..n_steps {
        let k2 = ctx.rhs(t + 0.5 * dt, &add(&q, &k1, 0.5 * dt));
        let k3 = ctx.rhs(t + 0.5 * dt, &add(&q, &k2, 0.5 * dt));
        let k4 = ctx.rhs(t + dt, &add(&q, &k3, dt));
        for i in 0..NS {
            q[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        t = (n + 1) as f64 * dt;
        // derivative at the new state: output accelerations, and k1 of the next step
        k1 = ctx.rhs(t, &q);
        if t >= SETTLE_T {
            let ac = k1[N];
            let ab = k1[N + 1];
            mx.acc_centre = mx.acc_centre.max(ac.abs());
            mx.acc_bogie = mx.acc_bogie.max((ac + LC * ab).abs()).max((ac - LC * ab).abs());
            for p in ctx.contact(t, &q) {
                mx.p_max = mx.p_max.max(p);
                mx.p_min = mx.p_min.min(p);
            }
        }
    }
    mx
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

fn check_case(speed_kmh: f64, wavelength: f64, amplitude: f64, x0: f64) {
    let speed = speed_kmh / 3.6;
    let trough = Trough { x0, lambda: wavelength, amp: amplitude };

    // Reference and its step-halving check.
    let r1 = rk4_reference(speed, trough, 1e-5);
    let r2 = rk4_reference(speed, trough, 5e-6);
    let names = ["P_max (N)", "P_min (N)", "|a| centre (m/s2)", "|a| bogie (m/s2)"];
    let v1 = [r1.p_max, r1.p_min, r1.acc_centre, r1.acc_bogie];
    let v2 = [r2.p_max, r2.p_min, r2.acc_centre, r2.acc_bogie];

    // The library.
    let model = Model::default_model();
    let mut sc = Scenario::new(
        speed,
        Settlement::Cosine(CosineTrough { start_m: x0, wavelength_m: wavelength, amplitude_m: amplitude }),
    );
    sc.rigid_track = true;
    let r = simulate(&model, &sc, &mut ()).unwrap();
    let m = r.maxima;
    let ours = [m.wheel_force_max_n, m.wheel_force_min_n, m.car_accel_centre_m_s2, m.car_accel_bogie_m_s2];

    println!(
        "case {speed_kmh} km/h, lambda = {wavelength} m, A = {} mm, x0 = {x0} m; library dt = {:.3e} s",
        amplitude * 1e3,
        r.dt_s
    );
    println!("{:<20} {:>16} {:>16} {:>10} {:>16} {:>10}", "quantity", "RK4 1e-5", "RK4 5e-6", "rel", "library", "rel");
    for i in 0..4 {
        println!(
            "{:<20} {:>16.6} {:>16.6} {:>10.3e} {:>16.6} {:>10.3e}",
            names[i],
            v1[i],
            v2[i],
            rel(v1[i], v2[i]),
            ours[i],
            rel(ours[i], v1[i])
        );
    }
    for i in 0..4 {
        assert!(
            rel(v1[i], v2[i]) < 5e-4,
            "RK4 not converged for {}: dt 1e-5 gives {}, dt 5e-6 gives {}",
            names[i],
            v1[i],
            v2[i]
        );
    }
    for i in 0..4 {
        assert!(
            rel(ours[i], v1[i]) < 5e-3,
            "library disagrees with RK4 on {} ({speed_kmh} km/h, lambda {wavelength} m): library {}, RK4 {}, rel {:.3e}",
            names[i],
            ours[i],
            v1[i],
            rel(ours[i], v1[i])
        );
    }
}

#[test]
fn rigid_track_300kmh_lambda20_a20mm_matches_rk4() {
    check_case(300.0, 20.0, 0.020, 45.288);
}

#[test]
fn rigid_track_200kmh_lambda10_a10mm_matches_rk4() {
    check_case(200.0, 10.0, 0.010, 45.288);
}
