//! NMPC settings: the `[controller]` keys that the outer loop uses, validated at
//! construction. Error fields are the scenario key paths (`controller.horizon`, ...).

use crate::error::{positive, Error, Result};
use crate::limits::check;

/// Largest horizon accepted (bounded work and memory): the schema's.
pub const MAX_HORIZON: usize = crate::limits::MAX_HORIZON as usize;
/// Largest number of iterations per sample accepted (bounded work): the schema's.
pub const MAX_ITERATIONS: usize = crate::limits::MAX_ITERATIONS as usize;

/// Discretisation of the model (44).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Discretisation {
    /// Explicit Euler (45), the paper's choice.
    #[default]
    Euler,
    /// Heun (explicit trapezoidal rule), inputs held over the sample.
    Heun,
}

/// How the horizon is initialised at each sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Initialisation {
    /// The previous improved vector shifted by one stage with `u_d` appended (31).
    #[default]
    Shift,
    /// The inverse-model vector (41)-(43), passed by the caller at each sample.
    InverseModel,
}

impl Discretisation {
    /// The scenario name.
    pub fn name(self) -> &'static str {
        match self {
            Discretisation::Euler => "euler",
            Discretisation::Heun => "heun",
        }
    }

    /// From the scenario name (`"euler"` | `"heun"`).
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "euler" => Ok(Discretisation::Euler),
            "heun" => Ok(Discretisation::Heun),
            _ => Err(Error::invalid(
                "controller.discretisation",
                "must be \"euler\" or \"heun\"",
                f64::NAN,
            )),
        }
    }
}

impl Initialisation {
    /// The scenario name.
    pub fn name(self) -> &'static str {
        match self {
            Initialisation::Shift => "shift",
            Initialisation::InverseModel => "inverse_model",
        }
    }

    /// From the scenario name (`"shift"` | `"inverse_model"`).
    pub fn from_name(name: &str) -> Result<Self> {
        match name {
            "shift" => Ok(Initialisation::Shift),
            "inverse_model" => Ok(Initialisation::InverseModel),
            _ => Err(Error::invalid(
                "controller.initialisation",
                "must be \"shift\" or \"inverse_model\"",
                f64::NAN,
            )),
        }
    }
}

/// Settings of the NMPC (`[controller]` keys).
#[derive(Debug, Clone, PartialEq)]
pub struct NmpcConfig {
    /// Horizon M (stages), `controller.horizon`.
    pub horizon: usize,
    /// Sample time t_s, s, `controller.sample_time`.
    pub sample_time: f64,
    /// Euler (45) or Heun, `controller.discretisation`.
    pub discretisation: Discretisation,
    /// Gauss-Newton iterations per sample, `controller.iterations`.
    pub iterations: usize,
    /// Relative regularisation: `mu = max(mu_relative * trace(S), mu_min)` (28), `controller.mu_relative`.
    pub mu_relative: f64,
    /// Floor of the regularisation (never 0), `controller.mu_min`.
    pub mu_min: f64,
    /// Armijo step width (halving at most 5 times), `controller.armijo`.
    pub armijo: bool,
    /// Pressure limits `[p_min, p_max]`, Pa absolute, `controller.pressure_limits`.
    pub pressure_limits: [f64; 2],
    /// Input-constraint penalty (38)-(39): `None` or the weight w, `controller.constraint_penalty`.
    pub constraint_penalty: Option<f64>,
    /// Intermediate error points (40): horizon indices in `1..M-1`, strictly increasing,
    /// `controller.intermediate_points`.
    pub intermediate_points: Vec<usize>,
    /// Weight of the mean-pressure row at the horizon end (0: no row), `controller.mean_pressure_weight`.
    pub mean_pressure_weight: f64,
    /// Shifted previous solution or inverse model, `controller.initialisation`.
    pub initialisation: Initialisation,
    /// Mass of the controller's model, kg, `controller.model_mass`.
    pub model_mass: f64,
}

impl Default for NmpcConfig {
    fn default() -> Self {
        NmpcConfig {
            horizon: 15,
            sample_time: 5e-3,
            discretisation: Discretisation::Euler,
            iterations: 1,
            mu_relative: 1e-9,
            mu_min: 1e-30,
            armijo: true,
            pressure_limits: [1.2e5, 6.8e5],
            constraint_penalty: None,
            intermediate_points: Vec::new(),
            mean_pressure_weight: 0.0,
            initialisation: Initialisation::Shift,
            model_mass: 30.0,
        }
    }
}

impl NmpcConfig {
    /// Checks every setting; the error names the first bad one by its scenario key.
    pub fn validate(&self) -> Result<()> {
        // The ranges of the keys are the scenario schema's; the standalone NMPC also runs M = 1 (the
        // closed loop refuses it, see `schema::check_horizon`).
        let m = self.horizon;
        if !(1..=MAX_HORIZON).contains(&m) {
            return Err(Error::invalid(
                "controller.horizon",
                "must be in 1..=200",
                m as f64,
            ));
        }
        check("controller.sample_time", self.sample_time)?;
        check("controller.iterations", self.iterations as f64)?;
        check("controller.mu_relative", self.mu_relative)?;
        positive("controller.mu_min", self.mu_min)?;
        let [lo, hi] = self.pressure_limits;
        check("controller.pressure_limits", lo)?;
        check("controller.pressure_limits", hi)?;
        if lo >= hi {
            return Err(Error::invalid(
                "controller.pressure_limits",
                "p_min must be below p_max",
                hi,
            ));
        }
        if let Some(w) = self.constraint_penalty {
            check("controller.constraint_penalty", w)?;
        }
        let mut prev = 0usize;
        for &i in &self.intermediate_points {
            if i < 1 || i >= m {
                return Err(Error::invalid(
                    "controller.intermediate_points",
                    "indices must lie in 1..M-1",
                    i as f64,
                ));
            }
            if i <= prev {
                return Err(Error::invalid(
                    "controller.intermediate_points",
                    "indices must be strictly increasing (no repeats)",
                    i as f64,
                ));
            }
            prev = i;
        }
        check("controller.mean_pressure_weight", self.mean_pressure_weight)?;
        positive("controller.model_mass", self.model_mass)?;
        Ok(())
    }

    /// Number of error points: the intermediate ones plus M.
    pub fn error_points(&self) -> usize {
        self.intermediate_points.len() + 1
    }

    /// Number of error rows: 2 per error point, 2 penalty rows (38)-(39) if on, 1 mean-pressure row if on.
    pub fn rows(&self) -> usize {
        2 * self.error_points()
            + if self.constraint_penalty.is_some() {
                2
            } else {
                0
            }
            + usize::from(self.mean_pressure_weight > 0.0)
    }
}
