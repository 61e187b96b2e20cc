//! The topics of a pm-axis recording, each field with its kind, unit and meaning: the one table the
//! writer, the JSON schemas, the Python reader and docs/recording.md read. Every message is a JSON object
//! whose first field is `t`, the run's time in s.

/// A field's JSON kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A number (null where it is not finite).
    Number,
    /// A whole number.
    Integer,
    /// true / false.
    Boolean,
    /// A text (null where there is none).
    Text,
}

impl Kind {
    /// The JSON-schema type.
    pub fn schema_type(self) -> &'static str {
        match self {
            Kind::Number => "[\"number\", \"null\"]",
            Kind::Integer => "\"integer\"",
            Kind::Boolean => "\"boolean\"",
            Kind::Text => "[\"string\", \"null\"]",
        }
    }

    /// Its name in docs/recording.md.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Number => "number",
            Kind::Integer => "integer",
            Kind::Boolean => "boolean",
            Kind::Text => "string",
        }
    }
}

/// One field of a topic's messages.
#[derive(Debug, Clone, Copy)]
pub struct Field {
    /// Its key in the JSON message.
    pub name: &'static str,
    /// Its kind.
    pub kind: Kind,
    /// Its unit ("" for none).
    pub unit: &'static str,
    /// What it is.
    pub doc: &'static str,
}

/// One topic.
#[derive(Debug, Clone, Copy)]
pub struct Topic {
    /// The MCAP topic.
    pub name: &'static str,
    /// The schema's name.
    pub schema: &'static str,
    /// When a message is written and what it holds.
    pub doc: &'static str,
    /// Its fields, in message order.
    pub fields: &'static [Field],
}

const fn f(name: &'static str, kind: Kind, unit: &'static str, doc: &'static str) -> Field {
    Field {
        name,
        kind,
        unit,
        doc,
    }
}

use Kind::{Boolean, Integer, Number, Text};

const T: Field = f("t", Number, "s", "time of the run");

/// Index of each topic in [`TOPICS`].
pub const MEASUREMENT: usize = 0;
/// See [`MEASUREMENT`].
pub const COMMAND: usize = 1;
/// See [`MEASUREMENT`].
pub const REFERENCE: usize = 2;
/// See [`MEASUREMENT`].
pub const CONTROLLER: usize = 3;
/// See [`MEASUREMENT`].
pub const NMPC: usize = 4;
/// See [`MEASUREMENT`].
pub const SUPERVISOR: usize = 5;
/// See [`MEASUREMENT`].
pub const TRUTH: usize = 6;
/// See [`MEASUREMENT`].
pub const TIMING: usize = 7;
/// See [`MEASUREMENT`].
pub const LEARNING: usize = 8;

/// Every topic, in channel order.
pub const TOPICS: &[Topic] = &[
    Topic {
        name: "/pm_axis/measurement",
        schema: "pm_axis.Measurement",
        doc: "every recorded sample: the measurement as the controller received it (faults applied)",
        fields: &[
            T,
            f("k", Integer, "", "inner sample index (t = k Dt)"),
            f("x_s", Number, "m", "measured carriage position x_S"),
            f("v_s", Number, "m/s", "measured velocity v_S"),
            f("p_l", Number, "Pa", "measured left muscle pressure (absolute)"),
            f("p_r", Number, "Pa", "measured right muscle pressure (absolute)"),
        ],
    },
    Topic {
        name: "/pm_axis/command",
        schema: "pm_axis.Command",
        doc: "every recorded sample: the spool commands in effect",
        fields: &[
            T,
            f("s_l", Number, "", "left spool command, in [-1, 1]"),
            f("s_r", Number, "", "right spool command, in [-1, 1]"),
        ],
    },
    Topic {
        name: "/pm_axis/reference",
        schema: "pm_axis.Reference",
        doc: "every recorded sample: the reference",
        fields: &[
            T,
            f("x_d", Number, "m", "reference position x_Sd"),
            f("v_d", Number, "m/s", "reference velocity"),
            f("a_d", Number, "m/s^2", "reference acceleration"),
            f("p_mean_d", Number, "Pa", "reference mean pressure p_Md"),
        ],
    },
    Topic {
        name: "/pm_axis/controller",
        schema: "pm_axis.Controller",
        doc: "every recorded sample: the desired pressures handed to the pressure loops and the observer",
        fields: &[
            T,
            f("p_l_des", Number, "Pa", "desired left pressure"),
            f("p_r_des", Number, "Pa", "desired right pressure"),
            f("f_hat", Number, "N", "disturbance estimate used (0 with the observer off)"),
            f("f_hat_observer", Number, "N", "the observer's estimate, also when compensation is off"),
        ],
    },
    Topic {
        name: "/pm_axis/nmpc",
        schema: "pm_axis.Nmpc",
        doc: "recorded samples at which the NMPC ran: its diagnostics",
        fields: &[
            T,
            f("error_norm_before", Number, "", "|e| at the initial input vector"),
            f("error_norm_after", Number, "", "|e| at the improved vector (null with Armijo off)"),
            f("iterations", Integer, "", "iterations done"),
            f("u_l", Number, "Pa", "applied input u_k, left pressure"),
            f("u_r", Number, "Pa", "applied input u_k, right pressure"),
            f("step_width", Number, "", "step width eta of the last iteration"),
            f("mu", Number, "", "regularisation mu of the last iteration"),
        ],
    },
    Topic {
        name: "/pm_axis/supervisor",
        schema: "pm_axis.Supervisor",
        doc: "every recorded sample when the supervisor runs: its level and safe state",
        fields: &[
            T,
            f("level", Integer, "", "0 normal, 1 fallback, 2 measurement fault, 3 safe state"),
            f("safe", Boolean, "", "true while the safe state is latched"),
            f("reason", Text, "", "the reason of the safe state (null outside it)"),
            f("action", Text, "", "the safe action (null outside the safe state)"),
        ],
    },
    Topic {
        name: "/pm_axis/truth",
        schema: "pm_axis.Truth",
        doc: "every recorded sample of a simulation: the truth plant's state",
        fields: &[
            T,
            f("x", Number, "m", "true position"),
            f("v", Number, "m/s", "true velocity"),
            f("p_l", Number, "Pa", "true left pressure"),
            f("p_r", Number, "Pa", "true right pressure"),
            f("s_l", Number, "", "true left spool position"),
            f("s_r", Number, "", "true right spool position"),
            f("end_stop_hit", Boolean, "", "true once the carriage touched an end stop"),
        ],
    },
    Topic {
        name: "/pm_axis/timing",
        schema: "pm_axis.Timing",
        doc: "every cycle of a runner recording: the loop's read, compute and write times and its lateness",
        fields: &[
            T,
            f("read_us", Number, "us", "time to read the measurement"),
            f("compute_us", Number, "us", "time of the controller's step"),
            f("write_us", Number, "us", "time to write the commands"),
            f("lateness_us", Number, "us", "wake-up minus deadline (null when the loop is not paced)"),
        ],
    },
    Topic {
        name: "/pm_axis/learning",
        schema: "pm_axis.Learning",
        doc: "every recorded sample with [controller.learning] on: which model is in use and why",
        fields: &[
            T,
            f("in_use", Text, "", "the model in use: prior, last_good or estimate"),
            f("state", Text, "", "learning, held (the supervisor's level 2 or above) or reverted"),
            f("reason", Text, "", "why it was last reverted: residual, tracking_error, supervisor, reset_fault (null: never)"),
            f("reverts", Integer, "", "reverts so far"),
            f("pressure_offset", Number, "Pa", "the pressure sensors' offset difference b_l - b_r in use"),
        ],
    },
];

/// The JSON schema of `topic` (jsonschema encoding, so Foxglove plots every field without setup).
pub fn json_schema(topic: &Topic) -> String {
    let mut s = format!(
        "{{\"title\": \"{}\", \"description\": \"{}\", \"type\": \"object\", \"properties\": {{",
        topic.schema, topic.doc
    );
    for (i, fl) in topic.fields.iter().enumerate() {
        let unit = if fl.unit.is_empty() {
            String::new()
        } else {
            format!(", {}", fl.unit)
        };
        s += &format!(
            "{}\"{}\": {{\"type\": {}, \"description\": \"{}{}\"}}",
            if i == 0 { "" } else { ", " },
            fl.name,
            fl.kind.schema_type(),
            fl.doc,
            unit
        );
    }
    s += "}}";
    s
}
