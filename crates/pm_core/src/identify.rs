//! Model evaluations for system identification, vectorised over samples: the force map (4), the volume
//! map (2), the guideway friction, the muscles' force hysteresis and the pressure response (3) of held muscles to valve commands
//! (ISO 6358 valve with spool lag). Each evaluates the one implementation the plant and the controller
//! use; nothing here re-states a formula.

use crate::effects::MaxwellSlip;
use crate::error::{finite, Error, Result};
use crate::model::Side;
use crate::params::{
    AxisModel, ForceMap, FrictionParams, HysteresisParams, PlantParams, VolumeMap,
};
use crate::plant::{Motion, Plant, NX};

fn same_length(field: &'static str, n: usize, m: usize) -> Result<()> {
    if n != m {
        return Err(Error::invalid(field, "must have the length of x", m as f64));
    }
    Ok(())
}

/// Unclipped force (4) of muscle `side` at carriage positions `x` (m, contraction by (1)) and absolute
/// pressures `p` (Pa), into `out` (N). With `Side::Left`, `x` is the contraction itself.
pub fn force_map_eval(
    map: &ForceMap,
    side: Side,
    x: &[f64],
    p: &[f64],
    out: &mut [f64],
) -> Result<()> {
    let model = AxisModel {
        force_map: *map,
        ..AxisModel::NOMINAL
    };
    eval_xp(x, p, out, |xi, pi| model.muscle_force(side, xi, pi))
}

/// Volume (2) of muscle `side` at carriage positions `x` (m, contraction by (1)) and absolute
/// pressures `p` (Pa), into `out` (m^3). With `Side::Left`, `x` is the contraction itself.
pub fn volume_eval(
    volume: &VolumeMap,
    side: Side,
    x: &[f64],
    p: &[f64],
    out: &mut [f64],
) -> Result<()> {
    let model = AxisModel {
        volume: *volume,
        ..AxisModel::NOMINAL
    };
    eval_xp(x, p, out, |xi, pi| {
        model.volume(model.contraction(side, xi), pi)
    })
}

/// `out[i] = f(x[i], p[i])` after checking the lengths.
fn eval_xp(x: &[f64], p: &[f64], out: &mut [f64], f: impl Fn(f64, f64) -> f64) -> Result<()> {
    same_length("p", x.len(), p.len())?;
    same_length("out", x.len(), out.len())?;
    for ((o, &xi), &pi) in out.iter_mut().zip(x).zip(p) {
        *o = f(xi, pi);
    }
    Ok(())
}

/// Guideway friction force at velocities `v` (m/s), into `out` (N).
pub fn friction_eval(friction: &FrictionParams, v: &[f64], out: &mut [f64]) -> Result<()> {
    if v.len() != out.len() {
        return Err(Error::invalid(
            "out",
            "must have the length of v",
            out.len() as f64,
        ));
    }
    for (o, &vi) in out.iter_mut().zip(v) {
        *o = friction.force(vi);
    }
    Ok(())
}

/// The hysteresis force `F_H` (N) of one muscle along the contraction path `dl` (m) at the gauge pressures
/// `p_gauge` (Pa), into `out`: the Maxwell-slip model of the plant ([`MaxwellSlip`]), relaxed at `dl[0]`,
/// the sliders moved to each sample in turn (`out[i]` after `dl[i]`). The parameters are checked as
/// `plant.hysteresis`'s.
pub fn hysteresis_eval(
    params: HysteresisParams,
    dl: &[f64],
    p_gauge: &[f64],
    out: &mut [f64],
) -> Result<()> {
    let params = params.validated()?;
    if p_gauge.len() != dl.len() {
        return Err(Error::invalid(
            "p_gauge",
            "must have the length of dl",
            p_gauge.len() as f64,
        ));
    }
    if out.len() != dl.len() {
        return Err(Error::invalid(
            "out",
            "must have the length of dl",
            out.len() as f64,
        ));
    }
    for (name, s) in [("dl", dl), ("p_gauge", p_gauge)] {
        if let Some(v) = s.iter().find(|v| !v.is_finite()) {
            return Err(Error::invalid(name, "must be finite", *v));
        }
    }
    let Some(&first) = dl.first() else {
        return Ok(());
    };
    let mut m = MaxwellSlip::new(params, first);
    for ((o, &d), &p) in out.iter_mut().zip(dl).zip(p_gauge) {
        m.update(d);
        *o = m.force(d, p);
    }
    Ok(())
}

/// Pressures of both muscles with the carriage held at `x` (m), starting at `p0` with closed spools,
/// for spool commands `commands[k] = (s_l, s_r)` each held for `dt` (zero-order hold): the plant's own
/// pressure dynamics (3), valve and spool lag, integrated by its RK4. Returns the `commands.len() + 1`
/// pressure pairs at the sample instants, the first being `p0`.
pub fn held_pressure_response(
    params: &PlantParams,
    x: f64,
    dt: f64,
    commands: &[[f64; 2]],
    p0: [f64; 2],
) -> Result<Vec<[f64; 2]>> {
    finite("x", x)?;
    let mut plant = Plant::new(*params)?;
    let state: [f64; NX] = [x, 0.0, p0[0], p0[1], 0.0, 0.0];
    plant.set_state(state)?;
    plant.set_motion(Motion::Held(x))?;
    let mut out = Vec::with_capacity(commands.len() + 1);
    out.push(p0);
    for c in commands {
        plant.step(c[0], c[1], dt)?;
        let s = plant.state();
        out.push([s[2], s[3]]);
    }
    Ok(out)
}

#[cfg(test)]
#[allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn evaluations_match_the_model() {
        let m = AxisModel::NOMINAL;
        let dl = [0.02, 0.155, 0.29];
        let p = [2e5, 4e5, 6e5];
        let mut f = [0.0; 3];
        force_map_eval(&m.force_map, Side::Right, &dl, &p, &mut f).unwrap();
        for i in 0..3 {
            assert_eq!(f[i], m.muscle_force(Side::Right, dl[i], p[i]));
        }
        let mut v = [0.0; 3];
        volume_eval(&m.volume, Side::Right, &dl, &p, &mut v).unwrap();
        for i in 0..3 {
            assert_eq!(v[i], m.volume(m.dl_max - dl[i], p[i]));
        }
        assert!(force_map_eval(&m.force_map, Side::Left, &dl, &p[..2], &mut f).is_err());
    }

    #[test]
    fn closed_valves_keep_the_pressure_and_a_fill_raises_it() {
        let p = PlantParams::RIG;
        let cmds = [[0.0, 0.0]; 10];
        let out = held_pressure_response(&p, 0.1, 1e-3, &cmds, [3e5, 2e5]).unwrap();
        assert_eq!(out.len(), 11);
        assert!((out[10][0] - 3e5).abs() < 1e-6 && (out[10][1] - 2e5).abs() < 1e-6);
        let cmds = [[1.0, -1.0]; 50];
        let out = held_pressure_response(&p, 0.1, 1e-3, &cmds, [3e5, 2e5]).unwrap();
        assert!(out[50][0] > 3.5e5 && out[50][1] < 1.9e5);
    }
}
