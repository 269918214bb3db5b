//! The equations of motion as a family of linear time-invariant systems, one per friction mode.
//!
//! The state is `z = [x, ẋ, u, u̇, v, v̇, drive…, 1]`: the horizontal positions and velocities of
//! M and mh, the vertical displacement of mv, the drive's units (see [`super::drive`]: for the
//! paper's sine one oscillator, `c = cos ωt`, `s = sin ωt`) and a constant that carries gravity
//! and kinetic friction. Within a mode `ż = A·z` exactly. The state's length `D` is a constant
//! of the type, 9 for the sine (`[x, ẋ, u, u̇, v, v̇, c, s, 1]`), more for other waveforms; every
//! type here defaults to 9.
//!
//! Raw SI entries span 1 to 1e12, so the state is scaled: lengths in nanometres and time in units
//! of `1/ω_h`, the period of the fastest horizontal mode over 2π. Every linear functional here
//! returns SI values when applied to the scaled state.

use super::drive::DrivePlan;
use crate::model::Design;
use nalgebra::{SMatrix, SVector};

/// State dimension of the sine drive.
pub const DIM: usize = 9;
/// A state vector (scaled units).
pub type State<const D: usize = DIM> = SVector<f64, D>;
/// A system or transition matrix (scaled units).
pub type Matrix<const D: usize = DIM> = SMatrix<f64, D, D>;

/// The entries the vertical motion's forces depend on in the 9-entry state (the stack's
/// deflection and rate, the drive's sine, gravity): the vertical acceleration and the normal
/// force on M read no others, in every mode ([`System::new`], [`System::matrix`]). A drive is
/// given 9 entries only where this holds ([`super::drive::DrivePlan`]).
pub const VERTICAL_TERMS: [usize; 4] = [idx::V, idx::VD, idx::S, idx::ONE];

/// Whether the functional `w` is zero outside `entries` (the structure the fast paths rely on).
pub fn depends_only_on<const D: usize>(w: &State<D>, entries: &[usize]) -> bool {
    w.iter()
        .enumerate()
        .all(|(i, v)| entries.contains(&i) || *v == 0.0)
}

/// Indices into the state.
pub mod idx {
    /// x, position of M.
    pub const X: usize = 0;
    /// ẋ.
    pub const XD: usize = 1;
    /// u, position of mh.
    pub const U: usize = 2;
    /// u̇.
    pub const UD: usize = 3;
    /// v, vertical displacement of mv.
    pub const V: usize = 4;
    /// v̇.
    pub const VD: usize = 5;
    /// cos ωt.
    pub const C: usize = 6;
    /// sin ωt.
    pub const S: usize = 7;
    /// The constant 1 (of the 9-entry state; in general the last entry, [`one`]).
    pub const ONE: usize = 8;
    /// The first entry of the drive's units.
    pub const DRIVE: usize = 6;
    /// The constant 1 of a state of `d` entries: the last.
    pub const fn one(d: usize) -> usize {
        d - 1
    }
}

/// The state of one contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Contact {
    /// At rest; static friction balances the applied force.
    Stuck,
    /// Sliding with positive velocity.
    Forward,
    /// Sliding with negative velocity.
    Backward,
    /// No normal force (main body only): the model's `y = 0` assumption is broken.
    Lifted,
}

impl Contact {
    /// +1, −1, or 0 (stuck or lifted): the sign of kinetic friction's opposition.
    pub fn sign(self) -> f64 {
        match self {
            Contact::Forward => 1.0,
            Contact::Backward => -1.0,
            Contact::Stuck | Contact::Lifted => 0.0,
        }
    }
    fn sliding(sign: f64) -> Contact {
        if sign > 0.0 {
            Contact::Forward
        } else {
            Contact::Backward
        }
    }
    fn index(self) -> usize {
        match self {
            Contact::Stuck => 0,
            Contact::Forward => 1,
            Contact::Backward => 2,
            Contact::Lifted => 3,
        }
    }
}

/// The friction mode: the state of contact 1 (M) and contact 2 (mh).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mode {
    /// Main body M on the substrate.
    pub main: Contact,
    /// Horizontal mass mh on the substrate.
    pub aux: Contact,
}

impl Mode {
    /// Index into a per-mode cache, 0..12.
    pub fn index(self) -> usize {
        self.main.index() * 3 + self.aux.index().min(2)
    }
}

/// What an event functional watches, so that the mode switch knows what happened.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    /// Velocity of a sliding contact reached zero (0 = main, 1 = aux).
    Halt(usize),
    /// The applied force on a stuck contact reached the friction limit.
    Break(usize),
    /// The normal force on M reached zero (lift-off).
    LiftOff,
    /// The normal force on M became positive again.
    Touchdown,
}

/// An event: `w·z` crossing zero from below.
#[derive(Clone, Copy, Debug)]
pub struct Event<const D: usize = DIM> {
    /// What it means.
    pub kind: EventKind,
    /// The functional (scaled state → SI value).
    pub w: State<D>,
    /// `w·A`, the functional's time derivative.
    pub wa: State<D>,
}

/// The design turned into the linear functionals and constants the integrator needs.
#[derive(Clone, Debug)]
pub struct System<const D: usize = DIM> {
    /// Seconds per scaled time unit.
    pub time_unit: f64,
    /// Scale of each state component (SI value × scale = scaled value).
    pub scale: State<D>,
    /// Angular drive frequency (rad/s).
    pub omega: f64,
    /// Internal force F on M, friction excluded (N).
    pub internal_force: State<D>,
    /// Normal force N on M (N).
    pub normal_force: State<D>,
    /// Horizontal and vertical drive voltages, times kV (N).
    pub drive_force_h: State<D>,
    /// Vertical drive force kV·Vv (N).
    pub drive_force_v: State<D>,
    /// The drive's units in the state: their rates, initial values and corners.
    pub drive: DrivePlan,
    /// Friction limit of mh, μ·mh·g (N).
    pub aux_friction_limit: f64,
    /// μ.
    pub mu: f64,
    /// M + mv (kg).
    pub main_inertia: f64,
    /// mh (kg).
    pub aux_mass: f64,
    /// mv (kg).
    pub vertical_mass: f64,
    /// k (N/m).
    pub stiffness: f64,
    /// b (N·s/m).
    pub damping: f64,
    /// g (m/s²).
    pub gravity: f64,
    /// The fastest horizontal natural angular frequency, √(k/m_red) (rad/s).
    pub omega_horizontal: f64,
    /// The vertical natural angular frequency √(k/mv) (rad/s).
    pub omega_vertical: f64,
}

/// Length unit of the scaled state (m).
const LENGTH_UNIT: f64 = 1e-9;

impl<const D: usize> System<D> {
    /// Derives the system of a design, whose drive fits `D` entries
    /// ([`super::drive::dimension`]).
    pub fn new(design: &Design) -> Self {
        let r = &design.robot;
        let d = &design.drive;
        let main_inertia = r.main_mass + r.vertical_mass;
        let reduced = main_inertia * r.horizontal_mass / (main_inertia + r.horizontal_mass);
        let omega_horizontal = (r.stiffness / reduced).sqrt();
        let omega_vertical = (r.stiffness / r.vertical_mass).sqrt();
        let time_unit = 1.0 / omega_horizontal;
        let (pos, vel) = (1.0 / LENGTH_UNIT, time_unit / LENGTH_UNIT);
        let plan = DrivePlan::new(design, D, time_unit);
        let mut scale = State::<D>::from_element(1.0);
        scale.as_mut_slice()[..idx::DRIVE].copy_from_slice(&[pos, vel, pos, vel, pos, vel]);
        plan.scale_slopes(&mut scale, time_unit);
        let si = |v: State<D>| v.component_div(&scale);

        let (drive_h, drive_v) = plan.forces::<D>(design);
        let mut force = -drive_h;
        force[idx::U] = r.stiffness;
        force[idx::X] = -r.stiffness;
        force[idx::UD] = r.damping;
        force[idx::XD] = -r.damping;
        let mut normal = drive_v;
        normal[idx::one(D)] += r.main_mass * r.gravity;
        normal[idx::V] = -r.stiffness;
        normal[idx::VD] = -r.damping;

        System {
            time_unit,
            scale,
            omega: d.omega(),
            internal_force: si(force),
            normal_force: si(normal),
            drive_force_h: si(drive_h),
            drive_force_v: si(drive_v),
            drive: plan,
            aux_friction_limit: r.friction_coefficient * r.horizontal_mass * r.gravity,
            mu: r.friction_coefficient,
            main_inertia,
            aux_mass: r.horizontal_mass,
            vertical_mass: r.vertical_mass,
            stiffness: r.stiffness,
            damping: r.damping,
            gravity: r.gravity,
            omega_horizontal,
            omega_vertical,
        }
    }

    /// A unit functional reading state component `i` in SI units.
    pub fn read(&self, i: usize) -> State<D> {
        let mut w = State::<D>::zeros();
        w[i] = 1.0 / self.scale[i];
        w
    }

    /// The system matrix of a mode (scaled units).
    pub fn matrix(&self, mode: Mode) -> Matrix<D> {
        // Build in SI, then scale: A_s[i][j] = A[i][j]·s_i/s_j·time_unit.
        let mut a = Matrix::<D>::zeros();
        a[(idx::X, idx::XD)] = 1.0;
        a[(idx::U, idx::UD)] = 1.0;
        a[(idx::V, idx::VD)] = 1.0;
        self.drive.rates(&mut a, self.omega);
        let one = idx::one(D);
        let unscale = |w: &State<D>| w.component_mul(&self.scale);
        let (force, normal) = (unscale(&self.internal_force), unscale(&self.normal_force));
        let main_row = match mode.main {
            Contact::Stuck => State::zeros(),
            Contact::Lifted => force / self.main_inertia,
            c => (force - normal * (c.sign() * self.mu)) / self.main_inertia,
        };
        let aux_row = match mode.aux {
            Contact::Stuck => State::zeros(),
            c => {
                let mut row = -force;
                row[one] -= c.sign() * self.aux_friction_limit;
                row / self.aux_mass
            }
        };
        let mut vertical_row = unscale(&self.drive_force_v);
        vertical_row[idx::V] = -self.stiffness;
        vertical_row[idx::VD] = -self.damping;
        vertical_row[one] += -self.vertical_mass * self.gravity;
        let vertical_row = vertical_row / self.vertical_mass;
        for j in 0..D {
            a[(idx::XD, j)] = main_row[j];
            a[(idx::UD, j)] = aux_row[j];
            a[(idx::VD, j)] = vertical_row[j];
        }
        // Most entries are zero, and stay so without the divisions.
        let mut scaled = Matrix::<D>::zeros();
        for i in 0..D {
            for j in 0..D {
                if a[(i, j)] != 0.0 {
                    scaled[(i, j)] = a[(i, j)] * self.scale[i] / self.scale[j] * self.time_unit;
                }
            }
        }
        scaled
    }

    /// The applied force (friction excluded) on contact `c` and its static friction limit.
    pub fn contact_load(&self, contact: usize, z: &State<D>) -> (f64, f64) {
        let force = self.internal_force.dot(z);
        if contact == 0 {
            (force, self.mu * self.normal_force.dot(z))
        } else {
            (-force, self.aux_friction_limit)
        }
    }

    /// A bound on the rounding of comparing the load with the limit at `z`: a few ulps of the
    /// sum of the magnitudes of both dot products' terms (at M the limit's terms are those of
    /// the normal force: the weight and the vertical stack's, which stay large as N crosses 0).
    fn load_rounding(&self, contact: usize, z: &State<D>) -> f64 {
        let terms =
            |w: &State<D>| -> f64 { w.iter().zip(z.iter()).map(|(w, x)| (w * x).abs()).sum() };
        let limit_terms = match contact {
            0 => self.mu * terms(&self.normal_force),
            _ => self.aux_friction_limit,
        };
        16.0 * f64::EPSILON * (terms(&self.internal_force) + limit_terms)
    }

    /// The events to watch in a mode, each `w·z` crossing zero from below.
    pub fn events(&self, mode: Mode, a: &Matrix<D>) -> Vec<Event<D>> {
        let mut out = Vec::with_capacity(4);
        let mut push = |kind, w: State<D>| {
            out.push(Event {
                kind,
                w,
                wa: a.tr_mul(&w),
            })
        };
        let force = self.internal_force;
        let normal = self.normal_force;
        let one = self.read(idx::one(D));
        match mode.main {
            Contact::Stuck => {
                push(EventKind::Break(0), force - normal * self.mu);
                push(EventKind::Break(0), -force - normal * self.mu);
            }
            Contact::Lifted => push(EventKind::Touchdown, normal),
            c => push(EventKind::Halt(0), -self.read(idx::XD) * c.sign()),
        }
        if mode.main != Contact::Lifted {
            push(EventKind::LiftOff, -normal);
        }
        match mode.aux {
            Contact::Stuck => {
                push(EventKind::Break(1), -force - one * self.aux_friction_limit);
                push(EventKind::Break(1), force - one * self.aux_friction_limit);
            }
            c => push(EventKind::Halt(1), -self.read(idx::UD) * c.sign()),
        }
        out
    }

    /// The mode after `event` fired at state `z`; may zero a halted velocity in `z`.
    pub fn switch(&self, mode: Mode, event: EventKind, z: &mut State<D>) -> Mode {
        let mut next = mode;
        match event {
            EventKind::Halt(c) => {
                z[if c == 0 { idx::XD } else { idx::UD }] = 0.0;
                let state = self.resting_contact(c, z);
                if c == 0 {
                    next.main = state
                } else {
                    next.aux = state
                }
            }
            EventKind::Break(c) => {
                let (load, _) = self.contact_load(c, z);
                if c == 0 {
                    next.main = Contact::sliding(load)
                } else {
                    next.aux = Contact::sliding(load)
                }
            }
            EventKind::LiftOff => next.main = Contact::Lifted,
            EventKind::Touchdown => {
                let vel = z[idx::XD];
                next.main = if vel == 0.0 {
                    self.resting_contact(0, z)
                } else {
                    Contact::sliding(vel)
                };
            }
        }
        next
    }

    /// A contact at zero velocity sticks if the load is within the limit, else it slides.
    ///
    /// A load within the rounding of the comparison counts as none: where the limit is zero
    /// too (M touching down with no horizontal drive) such a load has no sign, and sliding by
    /// it made the next instant halt it again, event after event at one time (the run failed
    /// as degenerate).
    fn resting_contact(&self, contact: usize, z: &State<D>) -> Contact {
        let (load, limit) = self.contact_load(contact, z);
        if load.abs() <= limit || load.abs() <= self.load_rounding(contact, z) {
            Contact::Stuck
        } else {
            Contact::sliding(load)
        }
    }

    /// The consistent mode of a state, from its velocities and loads.
    pub fn mode_of(&self, z: &State<D>) -> Mode {
        let pick = |c: usize, vel: f64| {
            if vel != 0.0 {
                Contact::sliding(vel)
            } else {
                self.resting_contact(c, z)
            }
        };
        let main = if self.normal_force.dot(z) <= 0.0 {
            Contact::Lifted
        } else {
            pick(0, z[idx::XD])
        };
        Mode {
            main,
            aux: pick(1, z[idx::UD]),
        }
    }

    /// Converts an SI state to scaled units.
    pub fn to_scaled(&self, si: &State<D>) -> State<D> {
        si.component_mul(&self.scale)
    }

    /// Converts a scaled state to SI units.
    pub fn to_si(&self, z: &State<D>) -> State<D> {
        z.component_div(&self.scale)
    }

    /// The drive's entries at a period boundary (phase zero): for the sine's oscillator
    /// (c, s) = (1, 0); and the constant 1.
    pub fn drive_at_start(&self, z: &mut State<D>) {
        self.drive.at_start(z.as_mut_slice());
        z[idx::one(D)] = 1.0;
    }

    /// A state (scaled) in SI units in the 9-entry state of the sine: itself for the sine,
    /// else its mechanical entries with the drive at phase zero. What a warm start and the
    /// caller of a run see of any drive.
    pub fn mechanical_si(&self, z: &State<D>) -> State {
        let si = self.to_si(z);
        let mut out = State::<DIM>::zeros();
        if D == DIM {
            out.as_mut_slice().copy_from_slice(si.as_slice());
            return out;
        }
        out.as_mut_slice()[..idx::DRIVE].copy_from_slice(&si.as_slice()[..idx::DRIVE]);
        out[idx::C] = 1.0;
        out[idx::ONE] = 1.0;
        out
    }
}
