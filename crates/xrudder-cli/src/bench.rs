//! `xrudder bench`: stub replaced below.
pub fn run(_quick: bool) -> anyhow::Result<()> {
    anyhow::bail!("bench: not built yet")
}
