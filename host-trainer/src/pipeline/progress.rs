//! Progress of pipelines, reported per stage (the CLI draws bars).

/// Progress of pipelines, possibly several running at once.
pub trait Progress: Sync {
    /// `stage` of one run has done `rollouts` more of its `total`.
    fn advance(&self, stage: &str, rollouts: usize, total: usize);
}

impl Progress for () {
    fn advance(&self, _: &str, _: usize, _: usize) {}
}

/// A `learn` progress callback that reports increments to `progress`.
pub(crate) fn reporter<'a>(
    progress: &'a dyn Progress,
    stage: String,
    total: usize,
) -> impl FnMut(usize) + 'a {
    let mut last = 0;
    move |done| {
        progress.advance(&stage, done.saturating_sub(last), total);
        last = done;
    }
}
