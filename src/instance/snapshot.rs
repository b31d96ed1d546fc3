//! Saved FMU states and their serialized form (inside the envelope of `core::blob`):
//!
//! ```text
//! call state u8 | interface u8 (0 none, 1 Co-Simulation, 2 Model Exchange) | value count u32 |
//! one f64 per table row (calculated rows 0) | start time f64 | stop-time flag u8 | stop time f64 |
//! Co-Simulation: the simulator's state (`numerics::cosim`) | the last target past its time f64
//! — or —  Model Exchange: time f64 |
//! state count u32 | states f64… | the discrete state (`numerics::exchange`)
//! ```
//! Every field is checked on the way in: a truncated, corrupted, foreign or inconsistent blob is
//! an error, never a state with NaN or out-of-range values.

use super::{check_run_time, check_states};
use crate::core::blob::{self, finite, Reader, Writer};
use crate::core::model::{Declaration, Interface};
use crate::core::variables;
use crate::numerics::cosim::{Sim, SimState};
use crate::numerics::exchange::Exchange;

/// What runs in a saved state.
pub enum SavedRuntime<D: Declaration> {
    Idle,
    CoSimulation(SimState<D>),
    ModelExchange(Exchange<D>),
}

impl<D: Declaration> SavedRuntime<D> {
    pub fn interface(&self) -> Option<Interface> {
        match self {
            SavedRuntime::Idle => None,
            SavedRuntime::CoSimulation(_) => Some(Interface::CoSimulation),
            SavedRuntime::ModelExchange(_) => Some(Interface::ModelExchange),
        }
    }
}

impl<D: Declaration> Clone for SavedRuntime<D> {
    fn clone(&self) -> Self {
        match self {
            SavedRuntime::Idle => SavedRuntime::Idle,
            SavedRuntime::CoSimulation(state) => SavedRuntime::CoSimulation(*state),
            SavedRuntime::ModelExchange(me) => SavedRuntime::ModelExchange(me.clone()),
        }
    }
}

/// Everything an FMU state holds: enough to continue bit for bit.
pub struct Snapshot<D: Declaration> {
    /// The version layer's state-machine state, as its own code.
    pub call_state: u8,
    /// One value per table row (calculated rows are 0 and unused).
    pub values: Vec<f64>,
    pub start_time: f64,
    pub stop_time: Option<f64>,
    /// Co-Simulation: the master's last target past the simulator's time (a rounding; 0
    /// otherwise), see `Instance::snapped`.
    pub snapped: f64,
    pub saved: SavedRuntime<D>,
}

impl<D: Declaration> Clone for Snapshot<D> {
    fn clone(&self) -> Self {
        Snapshot {
            call_state: self.call_state,
            values: self.values.clone(),
            start_time: self.start_time,
            stop_time: self.stop_time,
            snapped: self.snapped,
            saved: self.saved.clone(),
        }
    }
}

const IDLE: u8 = 0;
const CO_SIMULATION: u8 = 1;
const MODEL_EXCHANGE: u8 = 2;

pub fn serialize<D: Declaration>(snapshot: &Snapshot<D>, token: &str) -> Vec<u8> {
    let table = D::INFO.variables;
    let mut out = Writer::default();
    out.u8(snapshot.call_state);
    out.u8(match snapshot.saved {
        SavedRuntime::Idle => IDLE,
        SavedRuntime::CoSimulation(_) => CO_SIMULATION,
        SavedRuntime::ModelExchange(_) => MODEL_EXCHANGE,
    });
    out.u32(snapshot.values.len() as u32);
    for (v, &value) in table.iter().zip(&snapshot.values) {
        out.f64(if v.is_stored() { value } else { 0.0 });
    }
    serialize_time_fields(&mut out, snapshot.start_time, snapshot.stop_time);
    match &snapshot.saved {
        SavedRuntime::Idle => {}
        SavedRuntime::CoSimulation(state) => {
            Sim::<D>::write_state(state, &mut out);
            out.f64(snapshot.snapped);
        }
        SavedRuntime::ModelExchange(me) => {
            out.f64(me.time);
            out.u32(me.x.len() as u32);
            for &x in &me.x {
                out.f64(x);
            }
            Exchange::<D>::write_discrete(&me.discrete, &mut out);
        }
    }
    blob::seal(token, &out.into_bytes())
}

/// Parse and check a blob made by `serialize::<D>` with this token. Values are checked against
/// the table's limits here; the model's cross-checks by the caller.
pub fn deserialize<D: Declaration>(bytes: &[u8], token: &str) -> Result<Snapshot<D>, String> {
    let payload = blob::open(bytes, token)?;
    let mut r = Reader::new(payload);
    let call_state = r.u8()?;
    let interface = r.u8()?;
    let count = r.u32()? as usize;
    let table = D::INFO.variables;
    if count != table.len() {
        return Err(format!(
            "the serialized state has {count} values; this model has {}",
            table.len()
        ));
    }
    let mut values = Vec::with_capacity(count);
    for v in table {
        let value = r.f64()?;
        if v.is_stored() {
            v.check_value(value).map_err(|e| e.to_string())?;
        } else if value.to_bits() != 0 {
            return Err(format!(
                "the serialized state stores a value for the calculated {}",
                v.name
            ));
        }
        values.push(value);
    }
    let (start_time, stop_time) = deserialize_time_fields(&mut r)?;
    let mut snapped = 0.0;
    let saved = match interface {
        IDLE => SavedRuntime::Idle,
        CO_SIMULATION => {
            let state = Sim::<D>::read_state(&mut r, &values, start_time)?;
            snapped = r.finite("last target past the time")?;
            SavedRuntime::CoSimulation(state)
        }
        MODEL_EXCHANGE => {
            let time = r.finite("time")?;
            check_run_time(time, start_time).map_err(|e| format!("the serialized state's {e}"))?;
            let states = variables::states(table).len();
            let n = r.u32()? as usize;
            if n != states {
                return Err(format!(
                    "the serialized state has {n} continuous states; this model has {states}"
                ));
            }
            let x = (0..n)
                .map(|i| r.finite(&format!("continuous state {i}")))
                .collect::<Result<Vec<_>, _>>()?;
            check_states::<D>(&values, &x).map_err(|e| format!("the serialized state's {e}"))?;
            let discrete = Exchange::<D>::read_discrete(&mut r)?;
            SavedRuntime::ModelExchange(Exchange::from_parts(
                &values, start_time, time, x, discrete,
            ))
        }
        other => return Err(format!("the serialized state has interface code {other}")),
    };
    if !r.is_empty() {
        return Err("the serialized state's payload is longer than its fields".into());
    }
    Ok(Snapshot {
        call_state,
        values,
        start_time,
        stop_time,
        snapped,
        saved,
    })
}

/// start time f64 | stop-time flag u8 | stop time f64 (0 without one)
pub(crate) fn serialize_time_fields(out: &mut Writer, start_time: f64, stop_time: Option<f64>) {
    out.f64(start_time);
    out.flag(stop_time.is_some());
    out.f64(stop_time.unwrap_or(0.0));
}

/// The fields of `serialize_time_fields`, checked: a finite start, a stop time not before it.
pub(crate) fn deserialize_time_fields(r: &mut Reader) -> Result<(f64, Option<f64>), String> {
    let start_time = r.finite("start time")?;
    let has_stop = r.flag()?;
    let stop = r.f64()?;
    if !has_stop && stop.to_bits() != 0 {
        return Err("the serialized state has a stop time but no stop-time flag".into());
    }
    let stop_time = if has_stop {
        let stop = finite(stop, "stop time")?;
        if stop < start_time {
            return Err(format!(
                "the serialized state's stop time {stop} is before its start time {start_time}"
            ));
        }
        Some(stop)
    } else {
        None
    };
    Ok((start_time, stop_time))
}
