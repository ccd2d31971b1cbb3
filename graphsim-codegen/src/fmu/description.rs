//! `modelDescription.xml` (FMI 3.0) from a derived model and the variables
//! [`Layout`] gives its system.

use super::Options;
use crate::Derived;
use graphsim_core::Scenario;
use graphsim_core::equations::Equations;
use graphsim_core::fmi::{Layout, METHODS, Role, SolverSetting};
use graphsim_core::sim::{HybridSystem, InterpretedSystem};
use quick_xml::Writer;
use quick_xml::events::{BytesDecl, Event};
use std::collections::BTreeSet;
use std::io;

/// Units an engineer reads in another unit, with the factor FMI's `DisplayUnit` takes
/// (displayed = factor · value).
const DISPLAY_UNITS: [(&str, &str, f64); 4] = [
    ("rad/s", "rpm", 30.0 / std::f64::consts::PI),
    ("rad", "deg", 180.0 / std::f64::consts::PI),
    ("Pa", "bar", 1e-5),
    ("m^3/s", "l/min", 6e4),
];

/// What one variable says besides its role.
struct About {
    unit: Option<String>,
    description: String,
}

/// The model description, its instantiation token left as `{token}`.
pub(super) fn write(
    derived: &Derived,
    system: &InterpretedSystem,
    layout: &Layout,
    options: &Options,
    identifier: &str,
) -> io::Result<String> {
    let model = derived.graph.model();
    let scenario = options
        .scenario
        .as_deref()
        .and_then(|name| graphsim_core::sim::find_scenario(model, name).ok());
    let mut writer = Writer::new_with_indent(Vec::new(), b' ', 2);
    writer.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))?;
    let tool = format!("graphsim {}", env!("CARGO_PKG_VERSION"));
    // A model of components names its parts `front_axle.omega`, `stage[3].u_C`: FMI's
    // structured names, which importers show as a tree, where every name keeps their
    // grammar (a mode output of an edge with a numeric id, `mode.22`, does not); other
    // models keep the flat convention their FMUs always had.
    let names: Vec<String> = (layout.roles.iter())
        .map(|&role| layout.name(role, system))
        .collect();
    let structured =
        names.iter().any(|n| n.contains('.')) && names.iter().all(|n| is_structured(n));
    let convention = if structured { "structured" } else { "flat" };
    writer
        .create_element("fmiModelDescription")
        .with_attributes([
            ("fmiVersion", "3.0"),
            ("modelName", model.name.as_str()),
            ("description", model.description.as_str()),
            ("instantiationToken", super::TOKEN_PLACEHOLDER),
            ("generationTool", tool.as_str()),
            ("variableNamingConvention", convention),
        ])
        .write_inner_content(|w| {
            interfaces(w, options, identifier)?;
            unit_definitions(w, derived, system, layout)?;
            type_definitions(w)?;
            log_categories(w)?;
            default_experiment(w, scenario)?;
            w.create_element("ModelVariables")
                .write_inner_content(|w| {
                    variables(w, derived, system, layout, options, scenario)
                })?;
            w.create_element("ModelStructure")
                .write_inner_content(|w| structure(w, &derived.equations, layout))?;
            Ok(())
        })?;
    String::from_utf8(writer.into_inner()).map_err(io::Error::other)
}

fn interfaces(w: &mut Writer<Vec<u8>>, options: &Options, identifier: &str) -> io::Result<()> {
    if options.interfaces.model_exchange {
        w.create_element("ModelExchange")
            .with_attributes([
                ("modelIdentifier", identifier),
                ("canGetAndSetFMUState", "true"),
                ("canSerializeFMUState", "true"),
                ("providesDirectionalDerivatives", "true"),
                ("providesAdjointDerivatives", "true"),
                ("needsCompletedIntegratorStep", "false"),
            ])
            .write_empty()?;
    }
    if options.interfaces.co_simulation {
        w.create_element("CoSimulation")
            .with_attributes([
                ("modelIdentifier", identifier),
                ("canGetAndSetFMUState", "true"),
                ("canSerializeFMUState", "true"),
                ("providesDirectionalDerivatives", "true"),
                ("providesAdjointDerivatives", "true"),
                ("canHandleVariableCommunicationStepSize", "true"),
                ("hasEventMode", "true"),
                ("providesIntermediateUpdate", "false"),
                ("canReturnEarlyAfterIntermediateUpdate", "false"),
            ])
            .write_empty()?;
    }
    Ok(())
}

/// Every unit a variable names, with the display units engineers use for it.
fn unit_definitions(
    w: &mut Writer<Vec<u8>>,
    derived: &Derived,
    system: &InterpretedSystem,
    layout: &Layout,
) -> io::Result<()> {
    let mut units: Vec<String> = layout
        .roles
        .iter()
        .filter_map(|&role| about(derived, system, layout, role).unit)
        .collect();
    units.sort();
    units.dedup();
    if units.is_empty() {
        return Ok(());
    }
    w.create_element("UnitDefinitions")
        .write_inner_content(|w| {
            for unit in &units {
                let display: Vec<_> = DISPLAY_UNITS
                    .iter()
                    .filter(|(si, _, _)| si == unit)
                    .collect();
                let element = w
                    .create_element("Unit")
                    .with_attribute(("name", unit.as_str()));
                if display.is_empty() {
                    element.write_empty()?;
                    continue;
                }
                element.write_inner_content(|w| {
                    for (_, name, factor) in display {
                        w.create_element("DisplayUnit")
                            .with_attributes([("name", *name), ("factor", &factor.to_string())])
                            .write_empty()?;
                    }
                    Ok(())
                })?;
            }
            Ok(())
        })?;
    Ok(())
}

fn type_definitions(w: &mut Writer<Vec<u8>>) -> io::Result<()> {
    w.create_element("TypeDefinitions")
        .write_inner_content(|w| {
            w.create_element("EnumerationType")
                .with_attributes([
                    ("name", "graphsim.Method"),
                    ("description", "the integrator of a co-simulation step"),
                ])
                .write_inner_content(|w| {
                    for (k, method) in METHODS.iter().enumerate() {
                        w.create_element("Item")
                            .with_attributes([
                                ("name", method.to_string().as_str()),
                                ("value", &(k + 1).to_string()),
                            ])
                            .write_empty()?;
                    }
                    Ok(())
                })?;
            Ok(())
        })?;
    Ok(())
}

fn log_categories(w: &mut Writer<Vec<u8>>) -> io::Result<()> {
    w.create_element("LogCategories").write_inner_content(|w| {
        for (name, description) in [
            ("logEvents", "mode switches, with the time and the element"),
            ("logStatusError", "calls that fail, and why"),
            ("logStatusFatal", "internal errors"),
        ] {
            w.create_element("Category")
                .with_attributes([("name", name), ("description", description)])
                .write_empty()?;
        }
        Ok(())
    })?;
    Ok(())
}

fn default_experiment(w: &mut Writer<Vec<u8>>, scenario: Option<&Scenario>) -> io::Result<()> {
    let Some(scenario) = scenario else {
        return Ok(());
    };
    w.create_element("DefaultExperiment")
        .with_attributes([
            ("startTime", scenario.t_start.to_string().as_str()),
            ("stopTime", &scenario.stop.t_end.to_string()),
            ("tolerance", &scenario.solver.rtol.to_string()),
        ])
        .write_empty()?;
    Ok(())
}

/// Whether `name` is a name of FMI's structured convention: `der(` a name `)`, or
/// identifiers joined by `.`, each with an optional `[index]`.
fn is_structured(name: &str) -> bool {
    let inner = name
        .strip_prefix("der(")
        .and_then(|n| n.strip_suffix(')'))
        .unwrap_or(name);
    graphsim_core::expr::is_qualified_name(inner)
}

fn variables(
    w: &mut Writer<Vec<u8>>,
    derived: &Derived,
    system: &InterpretedSystem,
    layout: &Layout,
    options: &Options,
    scenario: Option<&Scenario>,
) -> io::Result<()> {
    let start_state = super::start_values(derived, system, layout, options);
    for (vr, &role) in layout.roles.iter().enumerate() {
        let name = layout.name(role, system);
        let vr = vr.to_string();
        let about = about(derived, system, layout, role);
        let mut attributes: Vec<(&str, &str)> = vec![("name", &name), ("valueReference", &vr)];
        if !about.description.is_empty() {
            attributes.push(("description", &about.description));
        }
        let (element, fields) = kind_of(role, system, layout, options, scenario, &start_state);
        attributes.extend(fields.iter().map(|(k, v)| (*k, v.as_str())));
        if let Some(unit) = &about.unit {
            attributes.push(("unit", unit));
            if let Some((_, display, _)) = DISPLAY_UNITS.iter().find(|(si, _, _)| si == unit) {
                attributes.push(("displayUnit", display));
            }
        }
        w.create_element(element)
            .with_attributes(attributes)
            .write_empty()?;
    }
    Ok(())
}

/// A variable's element (its type) and its causality, variability, start and the like.
fn kind_of(
    role: Role,
    system: &InterpretedSystem,
    layout: &Layout,
    options: &Options,
    scenario: Option<&Scenario>,
    start_state: &[f64],
) -> (&'static str, Vec<(&'static str, String)>) {
    let tunable = |start: String| {
        fields([
            ("causality", "parameter"),
            ("variability", "tunable"),
            ("start", &start),
        ])
    };
    match role {
        Role::Time => ("Float64", fields([("causality", "independent")])),
        Role::State(j) => {
            let causality = if layout.state_outputs[j].is_some() {
                "output"
            } else {
                "local"
            };
            let start = start_state[j].to_string();
            let exact = [
                ("causality", causality),
                ("initial", "exact"),
                ("start", &start),
            ];
            ("Float64", fields(exact))
        }
        Role::Derivative(j) => {
            let of = (1 + j).to_string();
            let local = [("causality", "local"), ("derivative", &of)];
            ("Float64", fields(local))
        }
        Role::Parameter(k) => ("Float64", tunable(system.parameters()[k].to_string())),
        Role::Input(_) if options.bake_inputs => ("Float64", fields([("causality", "local")])),
        Role::Input(_) => ("Float64", fields([("causality", "input"), ("start", "0")])),
        Role::Output(_) => ("Float64", fields([("causality", "output")])),
        Role::ElementMode(_) => (
            "Int32",
            fields([("causality", "output"), ("variability", "discrete")]),
        ),
        Role::Solver(SolverSetting::Method) => {
            let mut enumeration = fields([("declaredType", "graphsim.Method")]);
            enumeration.extend(tunable(solver_default(scenario, role)));
            ("Enumeration", enumeration)
        }
        Role::Solver(_) => ("Float64", tunable(solver_default(scenario, role))),
        _ => ("Float64", fields([("causality", "local")])),
    }
}

fn fields<const N: usize>(pairs: [(&'static str, &str); N]) -> Vec<(&'static str, String)> {
    pairs.iter().map(|(k, v)| (*k, (*v).to_owned())).collect()
}

/// The scenario's solver settings (or graphsim's defaults) for the FMU's parameters.
fn solver_default(scenario: Option<&Scenario>, role: Role) -> String {
    let solver = scenario.map(|s| s.solver.clone()).unwrap_or_default();
    match role {
        Role::Solver(SolverSetting::Method) => METHODS
            .iter()
            .position(|m| *m == solver.method)
            .map_or(1, |k| k + 1)
            .to_string(),
        Role::Solver(SolverSetting::RelativeTolerance) => solver.rtol.to_string(),
        _ => solver.atol.to_string(),
    }
}

/// A variable's unit and description, from the model file.
fn about(derived: &Derived, system: &InterpretedSystem, layout: &Layout, role: Role) -> About {
    let model = derived.graph.model();
    let none = |description: &str| About {
        unit: None,
        description: description.to_owned(),
    };
    match role {
        Role::Time => About {
            unit: Some("s".to_owned()),
            description: "time".to_owned(),
        },
        Role::Parameter(k) => model
            .parameters
            .iter()
            .find(|p| p.name == system.parameter_names()[k])
            .map_or_else(|| none(""), |p| described(&p.unit, &p.description)),
        Role::Input(k) => model
            .inputs
            .iter()
            .find(|i| i.name == system.input_names()[k])
            .map_or_else(|| none(""), |i| described(&i.unit, &i.description)),
        Role::State(j) => output_about(derived, &layout.states[j]),
        Role::Output(k) => output_about(derived, &system.output_names()[k]),
        Role::Derivative(j) => none(&format!("the rate of {}", layout.states[j])),
        Role::EventIndicator(k) => none(&indicator_description(system, k)),
        Role::ElementMode(k) => {
            let (element, modes) = &layout.elements[k];
            let list: Vec<String> = modes
                .iter()
                .enumerate()
                .map(|(i, m)| format!("{i} = {m}"))
                .collect();
            none(&format!("the mode of {element}: {}", list.join(", ")))
        }
        Role::Solver(SolverSetting::Method) => {
            none("the integrator of a co-simulation step (model exchange ignores it)")
        }
        Role::Solver(SolverSetting::RelativeTolerance) => {
            none("relative tolerance of a co-simulation step")
        }
        Role::Solver(_) => none("absolute tolerance of a co-simulation step"),
        _ => none(""),
    }
}

/// A unit and a description as the model file gives them (no unit where it says none).
fn described(unit: &str, description: &str) -> About {
    About {
        unit: (!unit.is_empty()).then(|| unit.to_owned()),
        description: description.to_owned(),
    }
}

/// An output's (or a state's) unit: the model's `[outputs]` entry, or the unit of the
/// domain variable it names.
fn output_about(derived: &Derived, name: &str) -> About {
    let graph = &derived.graph;
    let model = graph.model();
    if let Some(o) = model.outputs.iter().find(|o| o.name == name) {
        return described(&o.unit, &o.description);
    }
    let (edge, kind, description) = match model.variables.iter().find(|v| v.name == name) {
        Some(v) => (v.edge.clone(), v.variable, v.description.clone()),
        None => match derived
            .equations
            .modes
            .iter()
            .flat_map(|m| &m.states)
            .find(|s| s.name == name)
        {
            Some(s) => (s.edge.clone(), s.variable, String::new()),
            None => {
                return About {
                    unit: None,
                    description: String::new(),
                };
            }
        },
    };
    let unit = model
        .edges
        .iter()
        .position(|e| e.id == edge)
        .map(|e| graph.domain_of_edge(e).variable(kind).unit.clone());
    About { unit, description }
}

fn indicator_description(system: &InterpretedSystem, k: usize) -> String {
    let watched: Vec<String> = system
        .modes()
        .iter()
        .filter_map(|m| {
            m.guards
                .get(k)
                .map(|g| format!("{}: {} -> {}", m.name, g.element, g.to))
        })
        .collect();
    format!(
        "guard slot {k} (mode: element -> mode): {}",
        watched.join("; ")
    )
}

/// Outputs and state derivatives (each with what it can depend on in some mode), initial
/// unknowns and event indicators.
fn structure(w: &mut Writer<Vec<u8>>, equations: &Equations, layout: &Layout) -> io::Result<()> {
    let vr = |role: Role| layout.value_reference(role).to_string();
    let depends = Dependencies::of(equations, layout);
    let listed = |on: &Option<BTreeSet<u32>>| {
        on.as_ref()
            .map(|set| set.iter().map(u32::to_string).collect::<Vec<_>>().join(" "))
    };
    let outputs: Vec<(Role, Option<String>)> = layout
        .roles
        .iter()
        .filter_map(|&role| match role {
            Role::State(j) => layout.state_outputs[j].map(|k| (role, listed(&depends.outputs[k]))),
            Role::Output(k) => Some((role, listed(&depends.outputs[k]))),
            Role::ElementMode(_) => Some((role, None)),
            _ => None,
        })
        .collect();
    let element = |w: &mut Writer<Vec<u8>>, name: &str, role: Role, on: Option<&str>| {
        let reference = vr(role);
        let mut attributes = vec![("valueReference", reference.as_str())];
        attributes.extend(on.map(|on| ("dependencies", on)));
        w.create_element(name)
            .with_attributes(attributes)
            .write_empty()
            .map(|_| ())
    };
    for (role, on) in &outputs {
        element(w, "Output", *role, on.as_deref())?;
    }
    for (j, on) in depends.derivatives.iter().enumerate() {
        element(
            w,
            "ContinuousStateDerivative",
            Role::Derivative(j),
            listed(on).as_deref(),
        )?;
    }
    for role in outputs
        .iter()
        .map(|(role, _)| *role)
        .filter(|r| !matches!(r, Role::State(_)))
        .chain((0..layout.states.len()).map(Role::Derivative))
    {
        element(w, "InitialUnknown", role, None)?;
    }
    for k in 0..layout.event_indicators {
        element(w, "EventIndicator", Role::EventIndicator(k), None)?;
    }
    Ok(())
}

/// What each state derivative and each output can depend on in some mode, as the value
/// references of states and inputs; `None` where it can depend on every one.
struct Dependencies {
    derivatives: Vec<Option<BTreeSet<u32>>>,
    /// By the system's output index.
    outputs: Vec<Option<BTreeSet<u32>>>,
}

/// The longest dependency list the description writes: beyond it an unknown is declared
/// to depend on every known, which keeps the description, and the sets behind it, linear in
/// the model's size.
const LONGEST_DEPENDENCY_LIST: usize = 256;

impl Dependencies {
    /// From the sparsity of each mode's matrices: q̇ = M⁻¹ f, so a rate reaches every row
    /// M couples it to and each of those what f and M q̇ read (∂f/∂q, ∂(M q̇)/∂q, ∂f/∂u);
    /// an output reads ∂g/∂q's states, ∂g/∂u's inputs and what the rates in ∂g/∂q̇ read.
    /// A state some mode holds by a constraint, and every output of a derivation without
    /// the input and output Jacobians, can depend on everything.
    fn of(equations: &Equations, layout: &Layout) -> Dependencies {
        let p = equations.modes.first().map_or(0, |m| m.outputs.len());
        let mut depends = Dependencies {
            derivatives: vec![Some(BTreeSet::new()); layout.states.len()],
            outputs: vec![Some(BTreeSet::new()); p],
        };
        let state = |j: usize| layout.value_reference(Role::State(j));
        let input = |k: usize| layout.value_reference(Role::Input(k));
        let inputs = equations.inputs.len();
        for (m, (mode, mode_states)) in equations.modes.iter().zip(&layout.mode_states).enumerate()
        {
            let component = mass_components(mode);
            let io = mode.io_jacobians.as_ref();
            // What the rates of each group of rows M couples read.
            let mut reads: Vec<BTreeSet<u32>> = vec![BTreeSet::new(); mode_states.len()];
            for e in mode
                .jacobian
                .entries
                .iter()
                .chain(&mode.mass_jacobian.entries)
            {
                reads[component[e.row]].insert(state(mode_states[e.column]));
            }
            for (i, set) in reads.iter_mut().enumerate() {
                match io {
                    Some(io) => set.extend(
                        io.rhs_input
                            .entries
                            .iter()
                            .filter(|e| component[e.row] == i)
                            .map(|e| input(e.column)),
                    ),
                    None if component[i] == i => set.extend((0..inputs).map(input)),
                    None => {}
                }
            }
            let rate = |i: usize| capped(&reads[component[i]]);
            for (i, &j) in mode_states.iter().enumerate() {
                join(&mut depends.derivatives[j], rate(i));
            }
            for &held in &layout.held[m] {
                depends.derivatives[held] = None;
            }
            let Some(io) = io else {
                depends.outputs.fill(None);
                continue;
            };
            let mut outputs: Vec<Option<BTreeSet<u32>>> = vec![Some(BTreeSet::new()); p];
            for e in &io.output_state.entries {
                join(
                    &mut outputs[e.row],
                    Some(&BTreeSet::from([state(mode_states[e.column])])),
                );
            }
            for e in &io.output_input.entries {
                join(
                    &mut outputs[e.row],
                    Some(&BTreeSet::from([input(e.column)])),
                );
            }
            for e in &io.output_rate.entries {
                join(&mut outputs[e.row], rate(e.column));
            }
            for (on, more) in depends.outputs.iter_mut().zip(&outputs) {
                join(on, more.as_ref());
            }
        }
        for on in depends.derivatives.iter_mut().chain(&mut depends.outputs) {
            if on
                .as_ref()
                .is_some_and(|set| set.len() > LONGEST_DEPENDENCY_LIST)
            {
                *on = None;
            }
        }
        depends
    }
}

/// A set, or everything where it is longer than the description lists.
fn capped(set: &BTreeSet<u32>) -> Option<&BTreeSet<u32>> {
    (set.len() <= LONGEST_DEPENDENCY_LIST).then_some(set)
}

/// `on` ∪ `more`, where `None` is everything.
fn join(on: &mut Option<BTreeSet<u32>>, more: Option<&BTreeSet<u32>>) {
    match (on.as_mut(), more) {
        (Some(set), Some(more)) => set.extend(more),
        _ => *on = None,
    }
}

/// The rows M⁻¹ can couple, as groups: each row's group is named by its smallest row
/// (the connected components of M's pattern, by union-find).
fn mass_components(mode: &graphsim_core::equations::ModeEquations) -> Vec<usize> {
    let mut parent: Vec<usize> = (0..mode.states.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for e in &mode.mass_matrix.entries {
        let (a, b) = (root(&mut parent, e.row), root(&mut parent, e.column));
        let (low, high) = (a.min(b), a.max(b));
        parent[high] = low;
    }
    (0..parent.len()).map(|i| root(&mut parent, i)).collect()
}
