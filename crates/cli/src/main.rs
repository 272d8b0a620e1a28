//! `prism`: the command line. Errors are printed as one line and exit non-zero.

mod info;
mod render_cmd;
mod scene_arg;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "prism",
    version,
    about = "Prism: realistic and realtime rendering, every classic technique"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (a .toml file, a mesh file, or a built-in name) to an image.
    Render(render_cmd::RenderArgs),
    /// List the built-in scenes.
    Scenes,
    /// Summarise a scene, mesh or image file.
    Info {
        /// A scene (.toml or built-in name), mesh (.obj .ply .gltf .glb) or image (.png .jpg .exr .hdr .pfm).
        file: String,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render_cmd::run(args),
        Command::Scenes => {
            for (name, what) in prism_scene::builtin::BUILTINS {
                println!("{name:<18} {what}");
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Info { file } => info::run(&file).map(|()| ExitCode::SUCCESS),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            let msg = one_line(&e);
            eprintln!("prism: error: {msg}");
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, skipping causes whose text the message already
/// carries (our error types print their source inline).
fn one_line(e: &anyhow::Error) -> String {
    let mut msg = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !msg.contains(&text) {
            if !msg.is_empty() {
                msg.push_str(": ");
            }
            msg.push_str(&text);
        }
    }
    msg.replace('\n', " ")
}
