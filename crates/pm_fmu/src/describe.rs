//! The model description (`modelDescription.xml`) of an FMU, from the variable table of `variables`
//! and the scenario: the `instantiationToken` (the kind, pm-axis's version and a hash of the scenario
//! in the FMU's resources, which the binary checks), the units, the default experiment (the scenario's
//! duration at its inner sample time), the variables with their units and descriptions, the String
//! parameter `scenario` and the model structure.

use crate::variables::{Causality, Kind, Start, UNITS, VR_FIRST, VR_SCENARIO, VR_TIME};
use pm_core::scenario_file::ScenarioFile;
use pm_core::trajectory::Reference;
use std::fmt::Write;

/// pm-axis's version (the binary's and the model description's).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
/// The first bytes of a serialized FMU state.
pub const MAGIC: &[u8] = b"PMXFMUS1";

/// FNV-1a, 64 bits.
fn fnv1a(parts: &[&[u8]]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in parts {
        for b in *p {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
        h ^= 0xff;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The instantiation token of the `kind` FMU whose resources hold the scenario text `scenario`.
pub fn token(kind: Kind, scenario: &[u8]) -> String {
    let h = fnv1a(&[kind.name().as_bytes(), VERSION.as_bytes(), scenario]);
    format!("pm-axis/{VERSION}/{}/{h:016x}", kind.name())
}

/// `s` escaped for an XML attribute (newlines and tabs kept as character references).
fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            '\n' => o.push_str("&#10;"),
            '\r' => o.push_str("&#13;"),
            '\t' => o.push_str("&#9;"),
            c => o.push(c),
        }
    }
    o
}

fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().chain(c).collect())
        .unwrap_or_default()
}

/// A number as XML Schema's double, read back as the same value.
fn num(x: f64) -> String {
    format!("{x:?}")
}

/// The model description of the `kind` FMU for the scenario `toml` (the exact text its resources hold).
pub fn model_description(kind: Kind, toml: &str) -> Result<String, String> {
    let file = ScenarioFile::from_toml(toml).map_err(|e| e.to_string())?;
    let sim = &file.sim;
    let dt = sim.controller.inner_sample_time;
    let reference = Reference::from_moves(file.moves.clone(), dt).map_err(|e| e.to_string())?;
    // The model must build (a scenario the FMU could not run is refused here, not in a tool).
    crate::model::Model::new(kind, sim, &reference).map_err(|e| e.to_string())?;
    let s0 = pm_core::cascade::start_state_of(&sim.controller.model.axis, &reference);
    let name = if file.name.is_empty() {
        "scenario".to_string()
    } else {
        file.name.clone()
    };
    let (model_name, what) = match kind {
        Kind::Controller => (
            format!("pm-axis controller ({name})"),
            if sim.supervisor.enabled {
                "the cascaded NMPC of Aschemann and Schindele (NMPC every t_s, pressure loops and disturbance observer every inner sample) inside its supervisor"
            } else {
                "the cascaded NMPC of Aschemann and Schindele (NMPC every t_s, pressure loops and disturbance observer every inner sample)"
            },
        ),
        Kind::Rig => (
            format!("pm-axis rig ({name})"),
            "the simulated pneumatic-muscle axis: truth plant, measuring chain and sensors, and the scenario's faults",
        ),
    };
    let description = format!(
        "{} of the pm-axis scenario {name}. Communication step: a whole multiple of the inner sample time {} s.",
        capitalised(what),
        num(dt)
    );
    let mut x = String::new();
    let w = &mut x;
    // Writing into a String cannot fail.
    let _ = writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        w,
        r#"<fmiModelDescription fmiVersion="3.0" modelName="{}" instantiationToken="{}" description="{}" version="{VERSION}" license="MIT" generationTool="pm-axis {VERSION}" variableNamingConvention="flat">"#,
        escape(&model_name),
        token(kind, toml.as_bytes()),
        escape(&description),
    );
    let _ = writeln!(
        w,
        r#"  <CoSimulation modelIdentifier="{}" canHandleVariableCommunicationStepSize="true" fixedInternalStepSize="{}" canGetAndSetFMUState="true" canSerializeFMUState="true" hasEventMode="false" canReturnEarlyAfterIntermediateUpdate="false" providesIntermediateUpdate="false" maxOutputDerivativeOrder="0"/>"#,
        kind.model_identifier(),
        num(dt)
    );
    let _ = writeln!(w, "  <UnitDefinitions>");
    for u in UNITS {
        let _ = write!(w, r#"    <Unit name="{}">"#, escape(u.name));
        let mut base = String::new();
        for (n, e) in ["kg", "m", "s"].iter().zip(u.base) {
            if e != 0 {
                let _ = write!(base, r#" {n}="{e}""#);
            }
        }
        let _ = write!(w, "<BaseUnit{base}/>");
        for (d, f) in u.display {
            let _ = write!(w, r#"<DisplayUnit name="{d}" factor="{}"/>"#, num(*f));
        }
        let _ = writeln!(w, "</Unit>");
    }
    let _ = writeln!(w, "  </UnitDefinitions>");
    let _ = writeln!(w, "  <LogCategories>");
    let _ = writeln!(
        w,
        r#"    <Category name="logStatusError" description="Errors: a refused call or a failure of the model, with the message the C ABI gives (always sent)"/>"#
    );
    let _ = writeln!(
        w,
        r#"    <Category name="logEvents" description="Instantiation, initialisation, state restores (with debug logging on)"/>"#
    );
    let _ = writeln!(w, "  </LogCategories>");
    let _ = writeln!(
        w,
        r#"  <DefaultExperiment startTime="0.0" stopTime="{}" stepSize="{}"/>"#,
        num(sim.duration),
        num(dt)
    );
    let _ = writeln!(w, "  <ModelVariables>");
    let _ = writeln!(
        w,
        r#"    <Float64 name="time" valueReference="{VR_TIME}" causality="independent" variability="continuous" unit="s" description="Simulation time (the FMU's time: startTime plus the inner samples done times the inner sample time)"/>"#
    );
    for (vr, v) in (VR_FIRST..).zip(kind.variables()) {
        let mut extra = String::new();
        if !v.display_unit.is_empty() {
            let _ = write!(extra, r#" displayUnit="{}""#, v.display_unit);
        }
        let variability = match v.causality {
            Causality::Input => "continuous",
            Causality::Output => "discrete",
        };
        match v.start {
            Start::None => {}
            Start::Zero => extra.push_str(r#" start="0.0""#),
            Start::StartState(j) => {
                let _ = write!(extra, r#" start="{}""#, num(s0[j]));
            }
        }
        let _ = writeln!(
            w,
            r#"    <Float64 name="{}" valueReference="{vr}" causality="{}" variability="{variability}" unit="{}"{extra} description="{}"/>"#,
            v.name,
            v.causality.name(),
            v.unit,
            escape(v.description)
        );
    }
    let _ = writeln!(
        w,
        r#"    <String name="scenario" valueReference="{VR_SCENARIO}" causality="parameter" variability="fixed" description="The scenario as pm-axis TOML (also resources/scenario.toml): plant, sensors, controller, supervisor, faults, trajectory. Set it before the initialisation to run another scenario without exporting again."><Start value="{}"/></String>"#,
        escape(toml)
    );
    let _ = writeln!(w, "  </ModelVariables>");
    let _ = writeln!(w, "  <ModelStructure>");
    let n_in = kind.inputs();
    let outputs: Vec<u32> = (0..kind.outputs())
        .map(|i| VR_FIRST + (n_in + i) as u32)
        .collect();
    // The rig's outputs at a communication point are the measurement and truth of that sample, before
    // the inputs act: no direct feedthrough (an importer sees no algebraic loop through the rig).
    let deps = match kind {
        Kind::Controller => "",
        Kind::Rig => r#" dependencies="""#,
    };
    for o in &outputs {
        let _ = writeln!(w, r#"    <Output valueReference="{o}"{deps}/>"#);
    }
    for o in &outputs {
        let _ = writeln!(w, r#"    <InitialUnknown valueReference="{o}"/>"#);
    }
    let _ = writeln!(w, "  </ModelStructure>");
    let _ = writeln!(w, "</fmiModelDescription>");
    Ok(x)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_token_names_the_kind_and_changes_with_the_scenario() {
        let a = token(Kind::Controller, b"name = \"a\"");
        assert!(a.starts_with(&format!("pm-axis/{VERSION}/controller/")));
        assert_ne!(a, token(Kind::Controller, b"name = \"b\""));
        assert_ne!(a, token(Kind::Rig, b"name = \"a\""));
    }

    #[test]
    fn escaping_keeps_newlines() {
        assert_eq!(escape("a\n<\"&'"), "a&#10;&lt;&quot;&amp;&apos;");
    }
}
