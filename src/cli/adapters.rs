//! `postgrasp adapters`: the GPU adapters wgpu finds.

use anyhow::Result;

#[derive(clap::Args)]
pub struct AdaptersArgs {
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(a: AdaptersArgs) -> Result<()> {
    let list = postgrasp::cost::gpu::list_adapters();
    if a.json {
        println!("{}", serde_json::to_string_pretty(&list)?);
        return Ok(());
    }
    print!("{}", postgrasp::report::adapters_text(&list));
    Ok(())
}
