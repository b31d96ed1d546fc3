//! GearPairTorsional for Model Exchange: states θ1, ω1, the relative displacement q (dte) and its
//! rate, the dissipated energy and the input work; event indicators δ − b and δ + b on the mesh
//! deflection; between events the branch of f fixed at the last event.

use super::physics::{derivative, mesh, Params, State};
use super::table::*;
use super::{output, GearPairTorsional};
use crate::core::blob::{Reader, Writer};
use crate::core::model::{EventUpdate, ModelExchange};
use crate::models::backlash::Region;
use crate::numerics::fixed_step::Field;

fn state(x: &[f64]) -> State {
    State {
        theta1: x[0],
        omega1: x[1],
        relative: x[2],
        relative_rate: x[3],
        dissipated: x[4],
    }
}

/// The displacement scale for deciding the side of a boundary at an event (metres).
pub(super) fn scale(p: &Params) -> f64 {
    p.b.max(1e-9)
}

impl ModelExchange for GearPairTorsional {
    type Discrete = Region;

    fn initial(values: &[f64], _start_time: f64, x: &mut [f64]) -> Region {
        let p = Params::of(values);
        let y = State::of(
            &p,
            values[THETA1],
            values[OMEGA1],
            values[THETA2],
            values[OMEGA2],
        );
        x.copy_from_slice(&[y.theta1, y.omega1, y.relative, y.relative_rate, 0.0, 0.0]);
        Region::of(mesh(&p, &y).deflection, p.b)
    }

    fn derivatives(values: &[f64], _t: f64, x: &[f64], region: &Region, dx: &mut [f64]) {
        let p = Params::of(values);
        let y = state(x);
        let d = derivative(&p, Field::Branch(*region), &y);
        dx.copy_from_slice(&[
            d.theta1,
            d.omega1,
            d.relative,
            d.relative_rate,
            d.dissipated,
            p.t1 * y.omega1 - p.t2 * y.omega2(&p),
        ]);
    }

    fn event_indicators(values: &[f64], _t: f64, x: &[f64], _region: &Region, z: &mut [f64]) {
        let p = Params::of(values);
        let deflection = mesh(&p, &state(x)).deflection;
        z[0] = deflection - p.b;
        z[1] = deflection + p.b;
    }

    fn event_update(values: &[f64], _t: f64, x: &mut [f64], region: &mut Region) -> EventUpdate {
        let p = Params::of(values);
        let m = mesh(&p, &state(x));
        *region = Region::at_event(m.deflection, m.rate, p.b, scale(&p));
        EventUpdate::default()
    }

    fn step_completed(values: &[f64], _t: f64, x: &[f64], region: &Region) -> bool {
        let p = Params::of(values);
        let m = mesh(&p, &state(x));
        !region.holds(m.deflection, m.rate, p.b, scale(&p))
    }

    fn output(values: &[f64], _t: f64, x: &[f64], region: &Region, row: usize) -> f64 {
        let y = state(x);
        if row == DER_INPUT_WORK || row == INPUT_WORK {
            let p = Params::of(values);
            return match row {
                INPUT_WORK => x[5],
                _ => p.t1 * y.omega1 - p.t2 * y.omega2(&p),
            };
        }
        output(values, &y, x[5], *region, row)
    }

    fn write_discrete(region: &Region, out: &mut Writer) {
        region.write(out);
    }

    fn read_discrete(r: &mut Reader, _values: &[f64]) -> Result<Region, String> {
        Region::read(r)
    }
}
