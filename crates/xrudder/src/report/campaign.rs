//! TEMPORARY placeholder until the campaign report lands (helper branch camprep).
#![allow(missing_docs)]
use std::path::Path;

use crate::error::Result;
use crate::evaluate::campaign::results::{Manifest, Summary};

pub fn files(_m: &Manifest, _s: &Summary, _runs: &Path) -> Result<Vec<(String, Vec<u8>)>> {
    Ok(Vec::new())
}
