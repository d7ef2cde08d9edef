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
        Ok(())
    })?;
    sayln!(
        "wrote {}: project.toml and {} — fill them in (docs/PROJECT.md), then `syncal adjust {}`",
        args.output.display(),
        TABLE_TEMPLATES.map(|(n, _)| n).join(", "),
        args.output.join("project.toml").display()
    );
    Ok(())
}
