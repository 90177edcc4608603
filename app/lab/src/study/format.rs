//! How the study's report and its figures present what it measured.

/// A λ_priv as the study set it: the recipe stores the trainer's f32, which JSON reads back
/// as the nearest f64 (0.1 as 0.10000000149011612).
pub(crate) fn weight_text(lambda: f64) -> String {
    format!("{}", lambda as f32)
}

/// A drawing backend's error, as the study reports it.
pub(crate) fn err(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("drawing a figure: {e}")
}
