//! Time responses: the state sampled at a fixed rate, for `simulate --trace` and the explorer's
//! live sparklines.

use crate::dynamics::{system::idx, ChatterError, Contact, Integrator, Mode, Start};
use crate::model::Design;
use serde::Serialize;

/// The state at one instant, in SI units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Sample {
    /// Time since the start (s).
    pub t: f64,
    /// Position of M (m).
    pub x: f64,
    /// Position of mh (m).
    pub u: f64,
    /// Vertical displacement of mv (m).
    pub v: f64,
    /// Velocity of M (m/s).
    pub x_dot: f64,
    /// Velocity of mh (m/s).
    pub u_dot: f64,
    /// Normal force on M (N).
    pub normal_force: f64,
    /// State of contact 1 (M).
    pub main_contact: Contact,
    /// State of contact 2 (mh).
    pub aux_contact: Contact,
}

/// What a tracer needs of a run, whatever its state's length.
trait Run: Send {
    fn advance_to(&mut self, t: f64) -> Result<(), ChatterError>;
    /// The state in SI units (mechanical entries), the normal force on M and the mode.
    fn now(&self) -> (crate::dynamics::State, f64, Mode);
    fn set_cancel(&mut self, flag: crate::dynamics::CancelFlag);
}

impl<const D: usize> Run for Integrator<D> {
    fn advance_to(&mut self, t: f64) -> Result<(), ChatterError> {
        Integrator::advance_to(self, t, None)
    }
    fn now(&self) -> (crate::dynamics::State, f64, Mode) {
        let sys = self.system();
        let normal = sys.normal_force.dot(self.state());
        (sys.mechanical_si(self.state()), normal, self.mode())
    }
    fn set_cancel(&mut self, flag: crate::dynamics::CancelFlag) {
        Integrator::set_cancel(self, flag);
    }
}

/// Samples a run at a fixed interval, one sample per call.
pub struct Tracer {
    integ: Box<dyn Run>,
    interval: f64,
    index: u64,
    /// The time of the first sample (s): the run's start is this far into the motion.
    offset: f64,
}

impl Tracer {
    /// A tracer of `design` from `start`, sampling every `interval` seconds.
    pub fn new(design: &Design, start: Start, interval: f64) -> Self {
        Tracer {
            integ: crate::dynamics::with_size!(
                crate::dynamics::drive::dimension(design),
                N => Box::new(Integrator::<N>::sized(design, start)) as Box<dyn Run>
            ),
            interval,
            index: 0,
            offset: 0.0,
        }
    }

    /// The same tracer with its samples' times counted from `t0` (s): a run started on the
    /// steady orbit ([`Start::From`]) at the time the evaluation found it.
    pub fn starting_at(mut self, t0: f64) -> Self {
        self.offset = t0;
        self
    }

    /// Stops the run with `SimError::Cancelled` soon after `flag` is set (the explorer's
    /// streaming of a design that was replaced, or of an explorer that is quitting).
    pub fn set_cancel(&mut self, flag: crate::dynamics::CancelFlag) {
        self.integ.set_cancel(flag);
    }

    /// The sample at the present time, then the tracer moves one interval on.
    pub fn next_sample(&mut self) -> Result<Sample, ChatterError> {
        let t = self.index as f64 * self.interval;
        self.integ.advance_to(t)?;
        self.index += 1;
        let (si, normal_force, mode) = self.integ.now();
        Ok(Sample {
            t: t + self.offset,
            x: si[idx::X],
            u: si[idx::U],
            v: si[idx::V],
            x_dot: si[idx::XD],
            u_dot: si[idx::UD],
            normal_force,
            main_contact: mode.main,
            aux_contact: mode.aux,
        })
    }
}

/// The response over `duration` seconds at `sample_rate` samples per second (both ends included).
pub fn time_response(
    design: &Design,
    start: Start,
    duration: f64,
    sample_rate: f64,
) -> Result<Vec<Sample>, ChatterError> {
    samples(design, start, duration, sample_rate).collect()
}

/// The same samples as [`time_response`], one at a time, for traces too long to hold.
pub fn samples(
    design: &Design,
    start: Start,
    duration: f64,
    sample_rate: f64,
) -> impl Iterator<Item = Result<Sample, ChatterError>> {
    let interval = 1.0 / sample_rate;
    let count = (duration * sample_rate).round() as u64 + 1;
    let mut tracer = Tracer::new(design, start, interval);
    (0..count).map(move |_| tracer.next_sample())
}

/// Why a trace could not be written.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    /// The simulation failed.
    #[error("trace simulation failed: {0}")]
    Simulation(#[from] ChatterError),
    /// The output could not be written.
    #[error(transparent)]
    Write(#[from] std::io::Error),
}

/// Writes samples as CSV with a header naming each column and its unit, as they come, so that
/// memory stays flat however long the trace.
pub fn write_csv<W: std::io::Write>(
    out: W,
    samples: impl Iterator<Item = Result<Sample, ChatterError>>,
) -> Result<(), TraceError> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record([
        "t_s",
        "x_m",
        "u_m",
        "v_m",
        "x_dot_m_per_s",
        "u_dot_m_per_s",
        "normal_force_n",
        "main_contact",
        "aux_contact",
    ])
    .map_err(io_error)?;
    for s in samples {
        let s = s?;
        w.write_record([
            format!("{:e}", s.t),
            format!("{:e}", s.x),
            format!("{:e}", s.u),
            format!("{:e}", s.v),
            format!("{:e}", s.x_dot),
            format!("{:e}", s.u_dot),
            format!("{:e}", s.normal_force),
            contact_name(s.main_contact).to_string(),
            contact_name(s.aux_contact).to_string(),
        ])
        .map_err(io_error)?;
    }
    w.flush()?;
    Ok(())
}

/// The CSV writer only fails on I/O (records are plain strings).
fn io_error(e: csv::Error) -> std::io::Error {
    match e.into_kind() {
        csv::ErrorKind::Io(e) => e,
        other => std::io::Error::other(format!("{other:?}")),
    }
}

/// The name of a contact state in CSV and JSON.
pub fn contact_name(c: Contact) -> &'static str {
    match c {
        Contact::Stuck => "stuck",
        Contact::Forward => "forward",
        Contact::Backward => "backward",
        Contact::Lifted => "lifted",
    }
}
