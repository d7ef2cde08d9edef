//! `syncal init -o DIR`: a commented project template (project.toml and its tables with
//! their headers) to fill in; docs/PROJECT.md explains every key and column.

use clap::Args;
use std::path::PathBuf;
use syncal::error::Result;
use syncal::io::atomic::write_dir_atomic;
use syncal::io::project::{TABLE_TEMPLATES, TEMPLATE};

#[derive(Args, Debug)]
pub struct InitArgs {
    /// The project folder to create (refused if it exists and is not empty).
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
}

pub fn run(args: InitArgs) -> Result<()> {
    write_dir_atomic(&args.output, &[], |dir| {
        let write = |name: &str, text: &str| {
            let p = dir.join(name);
            std::fs::write(&p, text).map_err(|e| syncal::error::Error::io(&p, e))
        };
        write("project.toml", TEMPLATE)?;
        for (name, text) in TABLE_TEMPLATES {
            write(name, text)?;
        }
        write("qa.toml", syncal::report::qa::DEFAULT_THRESHOLDS_TOML)
    })?;
    let p = args.output.join("project.toml");
    sayln!(
        "wrote {}: project.toml and {}, qa.toml (QA thresholds) — fill them in (docs/PROJECT.md), then `syncal adjust {} -o OUT` and `syncal qa OUT --thresholds {}`.\nFrom an AT/SfM project (COLMAP, Metashape, OpenSfM, ODM, MicMac, Bundler, an EO table): `syncal import FORMAT PATH --exposures exposures.csv -o DIR` writes a project folder like this one (docs/PROJECT.md, \"From a real mission\").",
        args.output.display(),
        TABLE_TEMPLATES.map(|(n, _)| n).join(", "),
        p.display(),
        args.output.join("qa.toml").display()
    );
    Ok(())
}
