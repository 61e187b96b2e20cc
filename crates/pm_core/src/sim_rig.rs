//! The simulated rig: the truth plant, its measurement chain (delays, quantisation, the velocity reading,
//! the computation delay of the scenario's loop effects) and its sensors, started at rest at the
//! reference's start with the pressures at the flat equilibrium (47) of the controller's model and the
//! spools closed. One sample is one measurement, then one command held for the inner sample time.
//! `simulate` and the runner's `SimIo` both run it, so an unpaced runner loop reproduces `simulate`
//! sample for sample. A sample is all or nothing: [`SimRig::advance`] either moves the rig to the next
//! sample or, on an error, leaves it as it was. `simulation::ScenarioRig` adds the scenario's `[[faults]]` and
//! metrics: the one step sequence of `simulate` and of the C ABI's `pmx_rig`.

use crate::cascade::start_state_of;
use crate::effects::{CommandQueue, MeasurementChain};
use crate::error::Result;
use crate::faults::FaultEffects;
use crate::plant::{check_command, Motion, Plant};
use crate::scenario::SimConfig;
use crate::sensors::Sensors;
use crate::trajectory::Reference;

/// A simulated rig on the inner grid.
#[derive(Debug, Clone)]
pub struct SimRig {
    plant: Plant,
    sensors: Sensors,
    chain: MeasurementChain,
    queue: CommandQueue,
    k: usize,
    dt: f64,
}

impl SimRig {
    /// The plant, measurement chain and sensors of `cfg`, started for the controller's `reference`.
    pub fn new(cfg: &SimConfig, reference: &Reference) -> Result<Self> {
        let start = start_state_of(&cfg.controller.model.axis, reference);
        Self::with_start(cfg, start, Motion::Free)
    }

    /// The plant, measurement chain and sensors of `cfg`, started at `state` with the carriage moving
    /// as `motion` says (a test bench holding or driving it; the carriage is put on its path at once),
    /// the measurement chain's history starting there.
    pub fn with_start(cfg: &SimConfig, state: [f64; 6], motion: Motion) -> Result<Self> {
        cfg.controller.validate()?;
        let dt = cfg.controller.inner_sample_time;
        let mut plant = Plant::new(cfg.plant)?;
        plant.set_state(state)?;
        plant.set_motion(motion)?;
        let chain = MeasurementChain::new(
            cfg.effects,
            dt,
            cfg.plant.integration_step,
            &plant.state(),
            cfg.plant.atmospheric_pressure,
        )?;
        Ok(SimRig {
            plant,
            sensors: Sensors::new(cfg.sensors)?,
            chain,
            queue: CommandQueue::new(cfg.effects.compute_delay, dt),
            k: 0,
            dt,
        })
    }

    /// The truth plant (its state, end-stop flag).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The truth plant, for fault effects.
    pub fn plant_mut(&mut self) -> &mut Plant {
        &mut self.plant
    }

    /// The inner sample time, s.
    pub fn sample_time(&self) -> f64 {
        self.dt
    }

    /// What the pressure sensors read, averaged over `n` readings, with both muscles vented (the
    /// plant's atmospheric pressure): the start-up calibration's reading. Its noise comes from a stream
    /// of its own (the run's noise is the same with and without it).
    pub fn vented_reading(&self, n: usize, p_atm: f64) -> [f64; 2] {
        let s = self.plant.state();
        let vented = [s[0], s[1], p_atm, p_atm, 0.0, 0.0];
        let mut sensors = self.sensors.calibration_stream();
        let mut sum = [0.0; 2];
        let n = n.max(1);
        for _ in 0..n {
            let y = sensors.measure(&vented);
            sum[0] += y[2];
            sum[1] += y[3];
        }
        sum.map(|v| v / n as f64)
    }

    /// The measurement `(x_S, v_S, p_l, p_r)` of the current sample.
    pub fn measure(&mut self) -> Result<[f64; 4]> {
        let s = self.plant.state();
        self.chain
            .measure(self.k as f64 * self.dt, &s, &mut self.sensors)
    }

    /// Applies the spool commands `cmd` and advances the plant to the next sample. With a computation
    /// delay the command takes effect that long after its measurement: the plant is integrated up to
    /// each switching instant inside the sample with the command in effect before it. On an error (a
    /// command outside [-1, 1] or not finite, the plant's integration failing) nothing has changed.
    pub fn advance(&mut self, cmd: [f64; 2]) -> Result<()> {
        self.advance_with(cmd, None)
    }

    /// [`SimRig::advance`] with the plant's fault effects set to `effects` for the sample (`None`:
    /// as they are), also taken back on an error.
    pub fn advance_with(&mut self, cmd: [f64; 2], effects: Option<FaultEffects>) -> Result<()> {
        check_command("command[0]", cmd[0])?;
        check_command("command[1]", cmd[1])?;
        let marks = (self.plant.mark(), self.chain.mark(), self.queue.mark());
        if let Some(e) = effects {
            self.plant.set_fault_effects(e);
        }
        match self.integrate(cmd) {
            Ok(()) => {
                self.k += 1;
                Ok(())
            }
            Err(e) => {
                self.plant.rollback(&marks.0);
                self.chain.rollback(&marks.1);
                self.queue.rollback(&marks.2);
                Err(e)
            }
        }
    }

    /// The plant integrated over the sample under `cmd` and the command queue, the chain recording.
    fn integrate(&mut self, cmd: [f64; 2]) -> Result<()> {
        let (k, dt) = (self.k, self.dt);
        let (plant, chain, queue) = (&mut self.plant, &mut self.chain, &mut self.queue);
        let t = k as f64 * dt;
        if queue.delay() > 0.0 {
            queue.push(t, cmd)?;
            let (t_end, tol) = ((k + 1) as f64 * dt, 1e-9 * dt);
            let mut t_now = t;
            while let Some((t_sw, next)) = queue.next_switch(t_end, tol) {
                if t_sw - t_now > tol {
                    let c = queue.applied();
                    plant.step_with(c[0], c[1], t_sw - t_now, |ti, y| chain.record(ti, y))?;
                    t_now = t_sw;
                }
                queue.apply(next);
            }
            if t_end - t_now > tol {
                let c = queue.applied();
                plant.step_with(c[0], c[1], t_end - t_now, |ti, y| chain.record(ti, y))?;
            }
        } else {
            plant.step_with(cmd[0], cmd[1], dt, |ti, y| chain.record(ti, y))?;
        }
        Ok(())
    }
}
