//! `distray diff`.
use crate::image::diff::diff_files;
use anyhow::Result;
use std::path::Path;

pub fn run(a: &Path, b: &Path, json: bool) -> Result<()> {
    let r = diff_files(a, b)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!("{r}");
    }
    Ok(())
}
