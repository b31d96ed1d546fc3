//! What the reference knows about an instance (or an FMU state taken from one): the state of the
//! reference state machine, the stored values, the run's times, the Model Exchange states, and
//! the model's own discrete state (its `Oracle`).

use crate::common::known::{oracle, Oracle, Values};
use crate::common::reference::{Interface, State};
use crate::common::variables::{start, Model, Version};

/// What the FMI 2.0 instance that mirrors an FMI 3.0 Co-Simulation run has done.
#[derive(Clone, Copy, Debug)]
pub struct Mirror {
    /// It received every change the FMI 3.0 instance did, at the same time.
    pub synced: bool,
    pub time: f64,
    /// Its last step (start, end).
    pub last: Option<(f64, f64)>,
    /// The step the FMI 3.0 instance was asked for at the mirror's time, while that one has
    /// returned early and not yet reached an end: (communication point, step size).
    pub pending: Option<(f64, f64)>,
    /// Must the FMI 3.0 instance's values equal the mirror's bit for bit (else, after early
    /// returns, to 1e-9)?
    pub exact: bool,
}

pub const NEW_MIRROR: Mirror = Mirror {
    synced: true,
    time: 0.0,
    last: None,
    pending: None,
    exact: true,
};

pub struct Reference {
    pub version: Version,
    pub model: Model,
    pub interface: Interface,
    pub state: State,
    /// Stored values by table row (calculated rows NaN); the initial conditions as set.
    pub values: Vec<f64>,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    /// From the end of initialization: the time (Co-Simulation: the master's clock).
    pub time: f64,
    /// Model Exchange: the continuous states as last set (or changed at an event).
    pub x: Vec<f64>,
    /// Values for which finite results are not promised were set or stepped with.
    pub tainted: bool,
    pub oracle: Box<dyn Oracle>,
    /// Model Exchange: the last time event announced.
    pub next_event: Option<f64>,
    /// Co-Simulation: names the complete hidden state (two equal lineages give bit-identical
    /// results for the same step); 0 is the just-instantiated state.
    pub lineage: u64,
    /// FMI 3.0 Model Exchange: fmi3SetTime may not go before this (the last event, the end of
    /// initialization, a restored state's time, the second-last completed integrator step).
    pub earliest: f64,
    pub last_completed: Option<f64>,
    /// FMI 3.0 Co-Simulation: the last step (start, end) since initialization or a restore; the
    /// largest accepted distance of a communication point from the instance time; the mirror.
    pub last_step: Option<(f64, f64)>,
    pub time_slack: f64,
    pub mirror: Mirror,
}

impl Clone for Reference {
    fn clone(&self) -> Reference {
        Reference {
            values: self.values.clone(),
            x: self.x.clone(),
            oracle: self.oracle.boxed(),
            ..*self
        }
    }
}

impl Reference {
    pub fn fresh(version: Version, model: Model, interface: Interface) -> Reference {
        Reference {
            version,
            model,
            interface,
            state: State::Instantiated,
            values: model.info.variables.iter().map(start).collect(),
            start_time: 0.0,
            stop_time: None,
            time: 0.0,
            x: Vec::new(),
            tainted: false,
            oracle: oracle(model),
            next_event: None,
            lineage: 0,
            earliest: f64::NEG_INFINITY,
            last_completed: None,
            last_step: None,
            time_slack: 0.0,
            mirror: NEW_MIRROR,
        }
    }

    pub fn values(&self) -> Values<'_> {
        Values {
            model: self.model,
            rows: &self.values,
        }
    }

    pub fn row(&self, vr: u32) -> Option<usize> {
        self.model
            .info
            .variables
            .iter()
            .position(|v| v.value_reference == vr)
    }

    /// The fixed sub-step of Co-Simulation, if the model has one; else a hundredth of the default
    /// communication step stands for it.
    pub fn sub_step(&self) -> Option<f64> {
        self.oracle.sub_step(self.values())
    }

    pub fn unit_step(&self) -> f64 {
        self.sub_step().unwrap_or(self.model.step() / 100.0)
    }

    /// Finite outputs are promised now.
    pub fn predictable(&self) -> bool {
        !self.tainted && self.oracle.moderate(self.values(), self.start_time)
    }

    /// Time and continuous states as the FMU sees them now (Model Exchange; and before the end
    /// of initialization, both interfaces: those of the start values).
    pub fn view(&self) -> (f64, Vec<f64>) {
        if self.state.running() && self.interface.is_me() {
            (self.time, self.x.clone())
        } else {
            (self.start_time, self.initial_states())
        }
    }

    /// The continuous states at the start: the initial conditions as set; NaN for states that
    /// are calculated (GearPair's tangent vector, GearPairTorsional's dte): the FMU's are taken.
    pub fn initial_states(&self) -> Vec<f64> {
        self.model
            .states()
            .iter()
            .map(|v| match self.row(v.value_reference) {
                Some(row) if v.is_stored() => self.values[row],
                _ => f64::NAN,
            })
            .collect()
    }

    /// At an event (fmi3EnterEventMode, the end of initialization, a restored state): time may
    /// not go back before now, and the integrator steps count afresh.
    pub fn events_from_now(&mut self) {
        self.earliest = self.time;
        self.last_completed = None;
    }

    /// fmiXExitInitializationMode succeeded; `read`: the continuous states the FMU has then
    /// (Model Exchange), for those the reference does not know.
    pub fn start(&mut self, read: &[f64]) {
        let (t, mut x) = self.view();
        for (mine, theirs) in x.iter_mut().zip(read) {
            if mine.is_nan() {
                *mine = *theirs;
            }
        }
        self.time = t;
        self.events_from_now();
        self.tainted |= !self.oracle.moderate(self.values(), self.start_time);
        match self.interface {
            Interface::Me => {
                self.state = State::Event;
                self.x = x;
                self.next_event = None;
                let values = Values {
                    model: self.model,
                    rows: &self.values,
                };
                self.oracle.start(values, t, &self.x);
            }
            Interface::Cs { event_mode, .. } => {
                self.state = if event_mode {
                    State::Event
                } else {
                    State::Step
                };
                self.last_step = None;
                if self.mirror.synced {
                    self.mirror = Mirror {
                        time: t,
                        ..NEW_MIRROR
                    };
                }
            }
        }
    }
}
