//! The variables of the two FMUs: one table, read by the model description (`describe`), by the value
//! reference checks of `fmi3Get/SetFloat64` and by `pm_axis.fmu` for the table of docs/fmu.md.

/// Which FMU: the scenario's controller, or its simulated rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// The cascade (with the supervisor when `[supervisor] enabled`): the measurement in, spool
    /// commands out.
    Controller,
    /// The truth plant, sensors and faults: spool commands in, the measurement and the truth out.
    Rig,
}

impl Kind {
    /// Its name (`controller`, `rig`), as `pm-axis fmu KIND` takes it.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Controller => "controller",
            Kind::Rig => "rig",
        }
    }

    /// The kind of a name.
    pub fn from_name(name: &str) -> Option<Kind> {
        match name {
            "controller" => Some(Kind::Controller),
            "rig" => Some(Kind::Rig),
            _ => None,
        }
    }

    /// The FMU's `modelIdentifier` (the name of its shared library).
    pub fn model_identifier(self) -> &'static str {
        match self {
            Kind::Controller => "pm_axis_controller",
            Kind::Rig => "pm_axis_rig",
        }
    }

    /// Its Float64 variables, in value-reference order after `time`.
    pub fn variables(self) -> &'static [Var] {
        match self {
            Kind::Controller => CONTROLLER,
            Kind::Rig => RIG,
        }
    }

    /// The number of its Float64 inputs (the first variables of [`Kind::variables`]).
    pub fn inputs(self) -> usize {
        match self {
            Kind::Controller => 4,
            Kind::Rig => 2,
        }
    }

    /// The number of its Float64 outputs (after the inputs).
    pub fn outputs(self) -> usize {
        self.variables().len() - self.inputs()
    }
}

/// A variable's causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set by the importer before each step.
    Input,
    /// Computed by the FMU at each communication point.
    Output,
}

impl Causality {
    /// Its name in modelDescription.xml.
    pub fn name(self) -> &'static str {
        match self {
            Causality::Input => "input",
            Causality::Output => "output",
        }
    }
}

/// Where an input's start value comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// No start value (an output: calculated).
    None,
    /// Zero.
    Zero,
    /// Entry `i` of the controller's start state `(x_S, v_S, p_l, p_r, s_l, s_r)`.
    StartState(usize),
}

/// One Float64 variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Var {
    /// Its name.
    pub name: &'static str,
    /// Input or output.
    pub causality: Causality,
    /// Its unit (a `<Unit>` of [`UNITS`]).
    pub unit: &'static str,
    /// The unit tools show it in (a `<DisplayUnit>` of its unit), or "".
    pub display_unit: &'static str,
    /// Its start value (inputs only).
    pub start: Start,
    /// What it is.
    pub description: &'static str,
}

/// The value reference of the independent variable `time`.
pub const VR_TIME: u32 = 0;
/// The value reference of the String parameter `scenario` (the scenario's TOML text).
pub const VR_SCENARIO: u32 = 1000;
/// The value reference of the first Float64 variable of [`Kind::variables`] (then one by one).
pub const VR_FIRST: u32 = 1;

const fn input(
    name: &'static str,
    unit: &'static str,
    display_unit: &'static str,
    start: Start,
    description: &'static str,
) -> Var {
    Var {
        name,
        causality: Causality::Input,
        unit,
        display_unit,
        start,
        description,
    }
}

const fn output(
    name: &'static str,
    unit: &'static str,
    display_unit: &'static str,
    description: &'static str,
) -> Var {
    Var {
        name,
        causality: Causality::Output,
        unit,
        display_unit,
        start: Start::None,
        description,
    }
}

/// The controller FMU's variables.
pub const CONTROLLER: &[Var] = &[
    input("x_S", "m", "mm", Start::StartState(0), "Measured carriage position x_S"),
    input("v_S", "m/s", "", Start::StartState(1), "Measured carriage velocity v_S"),
    input("p_l", "Pa", "bar", Start::StartState(2), "Measured pressure of the left muscle (absolute)"),
    input("p_r", "Pa", "bar", Start::StartState(3), "Measured pressure of the right muscle (absolute)"),
    output("s_l", "1", "", "Spool command of the left valve in [-1, 1], computed from the inputs at the step's start and held over the step"),
    output("s_r", "1", "", "Spool command of the right valve in [-1, 1], computed from the inputs at the step's start and held over the step"),
    output("x_d", "m", "mm", "Reference position x_Sd of the step's last sample (the trajectory's, or the supervisor's braking profile)"),
    output("p_Md", "Pa", "bar", "Reference mean pressure p_Md of the step's last sample"),
    output("level", "1", "", "The supervisor's level: 0 normal, 1 fallback, 2 measurement fault, 3 safe state (0 without the supervisor)"),
    output("F_hat", "N", "", "Disturbance force estimate F_U used by the controller (0 with the observer off)"),
    output("F_hat_observer", "N", "", "The disturbance observer's estimate, also when its compensation is off"),
    output("p_l_d", "Pa", "bar", "Desired pressure of the left muscle handed to the pressure loops"),
    output("p_r_d", "Pa", "bar", "Desired pressure of the right muscle handed to the pressure loops"),
    output("nmpc_error", "1", "", "The NMPC's terminal error norm after its last iteration (0 before the first NMPC sample)"),
];

/// The rig FMU's variables.
pub const RIG: &[Var] = &[
    input(
        "s_l",
        "1",
        "",
        Start::Zero,
        "Spool command of the left valve in [-1, 1], held over the step",
    ),
    input(
        "s_r",
        "1",
        "",
        Start::Zero,
        "Spool command of the right valve in [-1, 1], held over the step",
    ),
    output(
        "x_S",
        "m",
        "mm",
        "Measured carriage position x_S (sensor effects and faults included)",
    ),
    output(
        "v_S",
        "m/s",
        "",
        "Measured carriage velocity v_S (sensor effects and faults included)",
    ),
    output(
        "p_l",
        "Pa",
        "bar",
        "Measured pressure of the left muscle, absolute (sensor effects and faults included)",
    ),
    output(
        "p_r",
        "Pa",
        "bar",
        "Measured pressure of the right muscle, absolute (sensor effects and faults included)",
    ),
    output("x_true", "m", "mm", "True carriage position of the plant"),
    output("v_true", "m/s", "", "True carriage velocity of the plant"),
    output(
        "p_l_true",
        "Pa",
        "bar",
        "True pressure of the left muscle (absolute)",
    ),
    output(
        "p_r_true",
        "Pa",
        "bar",
        "True pressure of the right muscle (absolute)",
    ),
    output(
        "spool_l",
        "1",
        "",
        "True spool position of the left valve (after its dynamics)",
    ),
    output(
        "spool_r",
        "1",
        "",
        "True spool position of the right valve (after its dynamics)",
    ),
];

/// A unit: its name, its SI base-unit exponents `(kg, m, s)` and its display units `(name, factor)`.
pub struct Unit {
    /// Its name.
    pub name: &'static str,
    /// Exponents of kg, m, s.
    pub base: [i32; 3],
    /// Display units: name and factor (display = factor * value).
    pub display: &'static [(&'static str, f64)],
}

/// Every unit the variables use.
pub const UNITS: &[Unit] = &[
    Unit {
        name: "s",
        base: [0, 0, 1],
        display: &[],
    },
    Unit {
        name: "m",
        base: [0, 1, 0],
        display: &[("mm", 1000.0)],
    },
    Unit {
        name: "m/s",
        base: [0, 1, -1],
        display: &[],
    },
    Unit {
        name: "Pa",
        base: [1, -1, -2],
        display: &[("bar", 1e-5)],
    },
    Unit {
        name: "N",
        base: [1, 1, -2],
        display: &[],
    },
    Unit {
        name: "1",
        base: [0, 0, 0],
        display: &[],
    },
];

/// The index into [`Kind::variables`] of the value reference `vr`, if it is a Float64 variable.
pub fn index_of(kind: Kind, vr: u32) -> Option<usize> {
    let i = vr.checked_sub(VR_FIRST)? as usize;
    (i < kind.variables().len()).then_some(i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_variable_has_a_defined_unit_and_a_description() {
        for kind in [Kind::Controller, Kind::Rig] {
            for (i, v) in kind.variables().iter().enumerate() {
                let u = UNITS.iter().find(|u| u.name == v.unit);
                assert!(u.is_some(), "{}", v.name);
                if !v.display_unit.is_empty() {
                    assert!(u.is_some_and(|u| u.display.iter().any(|d| d.0 == v.display_unit)));
                }
                assert!(!v.description.is_empty());
                assert_eq!(v.causality == Causality::Input, i < kind.inputs());
                assert_eq!(v.start == Start::None, v.causality == Causality::Output);
            }
        }
    }
}
