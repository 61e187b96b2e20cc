//! The serialisation of a saved state (`fmi3SerializeFMUState`) and its reading back: the bytes, and
//! the checks that refuse a damaged or foreign one.

use super::*;

fn put_u64(b: &mut Vec<u8>, v: u64) {
    b.extend_from_slice(&v.to_le_bytes());
}

fn put_f64(b: &mut Vec<u8>, v: f64) {
    b.extend_from_slice(&v.to_bits().to_le_bytes());
}

fn put_bytes(b: &mut Vec<u8>, v: &[u8]) {
    put_u64(b, v.len() as u64);
    b.extend_from_slice(v);
}

/// The serialisation of a saved state: `MAGIC`, the version, the kind, the phase and failure, the
/// scenario, the Float64 values (inputs as set, outputs), and with a model its start time, the samples
/// done and their inputs. Numbers little-endian, floats as their bits.
pub(super) fn serialize(s: &Snapshot) -> Result<Vec<u8>, String> {
    let st = &s.state;
    let mut b = Vec::new();
    b.extend_from_slice(MAGIC);
    put_bytes(&mut b, VERSION.as_bytes());
    b.push(match s.kind {
        Kind::Controller => 0,
        Kind::Rig => 1,
    });
    b.push(st.phase.code());
    b.push(u8::from(st.failed));
    put_bytes(&mut b, st.scenario.as_bytes());
    for v in &st.values[..s.kind.variables().len()] {
        put_f64(&mut b, *v);
    }
    match &st.running {
        None => b.push(0),
        Some(r) => {
            if r.log_full {
                return Err(format!(
                    "the run is past the {} samples whose inputs the FMU keeps (the stop time given to fmi3EnterInitializationMode, else the scenario's duration, at most {MAX_LOGGED_SAMPLES}): save and restore it with fmi3GetFMUState and fmi3SetFMUState instead",
                    r.reserved
                ));
            }
            b.push(1);
            put_f64(&mut b, r.start_time);
            put_u64(&mut b, r.reserved as u64);
            put_u64(&mut b, r.k);
            for v in &r.log {
                put_f64(&mut b, *v);
            }
        }
    }
    Ok(b)
}

/// Reads what [`serialize`] wrote.
struct Reader<'a> {
    b: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if self.b.len() < n {
            return Err("the serialized state is truncated".into());
        }
        let (h, t) = self.b.split_at(n);
        self.b = t;
        Ok(h)
    }

    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }

    fn u64(&mut self) -> Result<u64, String> {
        let mut a = [0u8; 8];
        a.copy_from_slice(self.take(8)?);
        Ok(u64::from_le_bytes(a))
    }

    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_bits(self.u64()?))
    }

    fn bytes(&mut self) -> Result<&'a [u8], String> {
        let n = self.u64()?;
        let n = usize::try_from(n).map_err(|_| "the serialized state is damaged".to_string())?;
        self.take(n)
    }
}

pub(super) fn deserialize(kind: Kind, bytes: &[u8]) -> Result<Snapshot, String> {
    let mut r = Reader { b: bytes };
    if r.take(MAGIC.len()).ok() != Some(MAGIC) {
        return Err("not a serialized state of a pm-axis FMU".into());
    }
    let version = r.bytes()?;
    if version != VERSION.as_bytes() {
        return Err(format!(
            "the state was serialized by pm-axis {}, this is {VERSION}",
            String::from_utf8_lossy(version)
        ));
    }
    let k_code = r.u8()?;
    let of = match k_code {
        0 => Kind::Controller,
        1 => Kind::Rig,
        _ => return Err("the serialized state is damaged".into()),
    };
    if of != kind {
        return Err(format!(
            "the state is of the {} FMU, this is the {} FMU",
            of.name(),
            kind.name()
        ));
    }
    let phase = Phase::of_code(r.u8()?).ok_or("the serialized state is damaged")?;
    let failed = r.u8()? != 0;
    let scenario = CString::new(r.bytes()?.to_vec())
        .map_err(|_| "the serialized state is damaged".to_string())?;
    let nv = kind.variables().len();
    let mut values = [0.0; MAX_VARS];
    for v in values.iter_mut().take(nv) {
        *v = r.f64()?;
    }
    let running = match r.u8()? {
        0 => None,
        1 => {
            let start_time = r.f64()?;
            let reserved =
                usize::try_from(r.u64()?).map_err(|_| "the serialized state is damaged")?;
            let k = r.u64()?;
            let n_in = kind.inputs();
            let n = usize::try_from(k).map_err(|_| "the serialized state is damaged")?;
            if r.b.len() != n.saturating_mul(n_in * 8) {
                return Err("the serialized state is damaged (its length)".into());
            }
            let file = scenario_of(&scenario)?;
            let reference = reference_of(&file)?;
            let mut model = Model::new(kind, &file.sim, &reference).map_err(|e| e.to_string())?;
            if reserved > MAX_LOGGED_SAMPLES || n > reserved {
                return Err("the serialized state is damaged (its sample counts)".into());
            }
            let mut log = Vec::with_capacity(reserved * n_in);
            for i in 0..n {
                let mut u = [0.0; 4];
                for x in u.iter_mut().take(n_in) {
                    *x = r.f64()?;
                }
                if let Err(e) = model.sample(&u[..n_in]) {
                    return Err(format!("replaying sample {i}: {e}"));
                }
                log.extend_from_slice(&u[..n_in]);
            }
            Some(Running {
                model,
                dt: file.sim.controller.inner_sample_time,
                start_time,
                k,
                log,
                reserved,
                log_full: false,
            })
        }
        _ => return Err("the serialized state is damaged".into()),
    };
    let state = State {
        phase,
        failed,
        scenario,
        values,
        running,
    };
    let snap = Snapshot { kind, state };
    // The replay must give the outputs that were saved, bit for bit.
    if let Some(run) = &snap.state.running {
        let mut out = [0.0; MAX_VARS];
        let n_in = kind.inputs();
        run.model.outputs(&mut out[n_in..nv]);
        if (n_in..nv).any(|i| out[i].to_bits() != snap.state.values[i].to_bits()) {
            return Err("replaying the saved inputs does not give the saved outputs".into());
        }
    }
    Ok(snap)
}
