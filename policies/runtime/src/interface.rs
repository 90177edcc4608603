//! The model interface a policy needs, checked on a session's declared inputs and outputs.

use ort::value::{Outlet, TensorElementType, ValueType};

/// Input `image`: `uint8 [N, 96, 96, 3]`.
pub const IMAGE: &str = "image";
/// Input `proprio`: `float [N, 11]`.
pub const PROPRIO: &str = "proprio";
/// Output `action`: `float [N, 6]`.
pub const ACTION: &str = "action";
/// Output `state`: `float [N, 15]`.
pub const STATE: &str = "state";

/// What validation learnt about the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Interface {
    /// Whether the inputs take any batch size (a symbolic first dimension) or only one sample.
    pub dynamic_batch: bool,
    /// Whether it predicts the scene state (an output `state`).
    pub has_state: bool,
}

fn describe(v: &ValueType) -> String {
    match (v.tensor_type(), v.tensor_shape()) {
        (Some(t), Some(s)) => format!("{t:?} {:?}", &**s),
        _ => "not a tensor".into(),
    }
}

/// Checks one value: element type, rank, a batch dimension that is symbolic or 1 (inputs) or
/// anything (outputs), and the remaining dimensions. Returns whether the batch is symbolic.
fn check(
    outlet: &Outlet,
    ty: TensorElementType,
    rest: &[i64],
    input: bool,
) -> Result<bool, String> {
    let v = outlet.dtype();
    let dims: Vec<String> = rest.iter().map(i64::to_string).collect();
    let expected = format!("{ty:?} [N, {}]", dims.join(", "));
    let bad = || {
        format!(
            "`{}` is {}, expected {expected}",
            outlet.name(),
            describe(v)
        )
    };
    let (Some(t), Some(shape)) = (v.tensor_type(), v.tensor_shape()) else {
        return Err(bad());
    };
    if t != ty || shape.len() != rest.len() + 1 || shape[1..] != *rest {
        return Err(bad());
    }
    if input && !(shape[0] == -1 || shape[0] == 1) {
        return Err(bad());
    }
    Ok(shape[0] == -1)
}

fn find<'a>(list: &'a [Outlet], name: &str, kind: &str) -> Result<&'a Outlet, String> {
    list.iter().find(|o| o.name() == name).ok_or_else(|| {
        let have: Vec<&str> = list.iter().map(Outlet::name).collect();
        format!("no {kind} `{name}` (it has {have:?})")
    })
}

/// Inputs exactly `image` and `proprio`; outputs include `action`, and `state` exactly when the
/// architecture has a state head.
pub(crate) fn validate(
    inputs: &[Outlet],
    outputs: &[Outlet],
    arch: pfp_net::Arch,
) -> Result<Interface, String> {
    let mut names: Vec<&str> = inputs.iter().map(Outlet::name).collect();
    names.sort_unstable();
    if names != [IMAGE, PROPRIO] {
        return Err(format!(
            "inputs are {names:?}, expected [\"{IMAGE}\", \"{PROPRIO}\"]"
        ));
    }
    let side = pfp_api::IMAGE_SIDE as i64;
    let image = check(
        find(inputs, IMAGE, "input")?,
        TensorElementType::Uint8,
        &[side, side, 3],
        true,
    )?;
    let proprio = check(
        find(inputs, PROPRIO, "input")?,
        TensorElementType::Float32,
        &[pfp_api::PROPRIO_DIM as i64],
        true,
    )?;
    check(
        find(outputs, ACTION, "output")?,
        TensorElementType::Float32,
        &[6],
        false,
    )?;
    let has_state = outputs.iter().any(|o| o.name() == STATE);
    if has_state != arch.has_state() {
        return Err(format!(
            "a `{arch}` network {} a `{STATE}` output, and this file {}",
            if arch.has_state() { "has" } else { "has no" },
            if has_state { "has one" } else { "has none" }
        ));
    }
    if has_state {
        check(
            find(outputs, STATE, "output")?,
            TensorElementType::Float32,
            &[15],
            false,
        )?;
    }
    Ok(Interface {
        dynamic_batch: image && proprio,
        has_state,
    })
}
