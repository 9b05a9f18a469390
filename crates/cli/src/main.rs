//! `glossy`: render, and more, for real-time glossy reflections on planar surfaces.

mod args;
mod bench;
mod export;
mod figures;
mod paper_figures;
mod readme_pictures;
mod render;
mod scene_args;
mod view;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = args::Cli::parse();
    let result = match cli.command {
        args::Command::Render(args) => render::run(&args),
        args::Command::Figures(args) if args.readme => readme_pictures::run(&args),
        args::Command::Figures(args) => figures::run(&args),
        args::Command::Export(args) => export::run(&args),
        args::Command::PaperFigures(args) => paper_figures::run(&args),
        args::Command::Bench(args) => bench::run(&args),
        args::Command::View(args) => view::run(&args),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            // One line: the error and its causes joined by ": ".
            eprintln!("error: {error:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
