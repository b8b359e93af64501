//! # cobuild — the app
//!
//! Puts the Cobuild plugins together: the command line ([`cli`]), configuration
//! ([`config`]), mode selection (desktop now; VR through `cobuild_xr`), the site
//! scene ([`scene`]) and the desktop camera ([`camera`]). Each plugin lives in its
//! own crate under `plugins/` and can be reused without this one.

pub mod bim_cli;
pub mod camera;
pub mod cli;
pub mod config;
pub mod desktop;
pub mod scene;

use std::process::ExitCode;

use cobuild_task::{Journal, Site, TaskState};

use crate::cli::{Cli, Command, RunArgs, XrMode};
use crate::config::Config;
use crate::desktop::SessionInfo;
use crate::scene::SiteModel;

/// Why the app could not start; each names the file or setting at fault.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error(transparent)]
    Config(#[from] config::ConfigError),
    #[error(transparent)]
    Site(#[from] cobuild_task::SiteError),
    #[error(transparent)]
    Journal(#[from] cobuild_task::JournalError),
    #[error("{0}")]
    Xr(String),
    #[error("eval: {0}")]
    Cases(String),
    #[error("{0}")]
    Bim(String),
}

/// The site the configuration names, or the built-in drywall lab.
pub fn load_site(config: &Config) -> Result<Site, StartError> {
    Ok(match &config.site {
        Some(path) => Site::from_path(path)?,
        None => Site::drywall_lab(),
    })
}

/// Opens the journal and rebuilds the installed state from it.
pub fn open_state(
    config: &Config,
    site: &Site,
) -> Result<(SiteModel, SessionInfo, Journal), StartError> {
    let path = config.journal_path(site.name());
    let mut journal = Journal::open(&path, site)?;
    let recovery = journal.recover(site)?;
    let mut notes = Vec::new();
    if !recovery.interrupted.is_empty() {
        let tasks: Vec<String> = recovery.interrupted.iter().map(|t| t.to_string()).collect();
        notes.push(format!(
            "interrupted before completion: {} — check the robot before retrying",
            tasks.join(", ")
        ));
    }
    for (seq, why) in &recovery.refused {
        notes.push(format!("journal event {seq} not replayed: {why}"));
    }
    let state: TaskState = recovery.state;
    Ok((
        SiteModel {
            site: site.clone(),
            state,
        },
        SessionInfo {
            mode: "desktop mode".into(),
            journal: path,
            notice: (!notes.is_empty()).then(|| notes.join("; ")),
        },
        journal,
    ))
}

/// Decides the display mode. VR play mode arrives with `cobuild_xr`; until then
/// `--xr` falls back to the desktop with one line saying so, and `--xr=require`
/// is an error.
pub fn choose_mode(xr: XrMode) -> Result<Option<String>, StartError> {
    match xr {
        XrMode::Off => Ok(None),
        XrMode::Auto => Ok(Some("VR play mode is not available in this build: continuing in desktop mode".into())),
        XrMode::Require => Err(StartError::Xr(
            "--xr=require: VR play mode is not available in this build (no OpenXR support compiled in)".into(),
        )),
    }
}

fn run(args: &RunArgs) -> Result<ExitCode, StartError> {
    let config = Config::load(args, |k| std::env::var(k).ok())?;
    let site = load_site(&config)?;
    let fallback = choose_mode(config.xr)?;
    let (model, mut session, journal) = open_state(&config, &site)?;
    if let Some(line) = fallback {
        eprintln!("cobuild: {line}");
        session.notice = Some(match session.notice {
            Some(n) => format!("{line}; {n}"),
            None => line,
        });
    }
    let mut app = desktop::desktop_app(&config, model, session, journal, args);
    Ok(match app.run() {
        bevy::app::AppExit::Success => ExitCode::SUCCESS,
        bevy::app::AppExit::Error(code) => ExitCode::from(code.get()),
    })
}

/// `cobuild eval`: exit 0 when every case passed, 1 when some failed.
fn run_eval(args: &RunArgs, eval: &cli::EvalArgs) -> Result<ExitCode, StartError> {
    let config = Config::load(args, |k| std::env::var(k).ok())?;
    let site = load_site(&config)?;
    let mut cases = Vec::new();
    for path in &eval.cases {
        let text = std::fs::read_to_string(path)
            .map_err(|e| StartError::Cases(format!("{}: {e}", path.display())))?;
        let parsed = cobuild_dialogue::eval::parse_cases(&text, &path.display().to_string())
            .map_err(|e| StartError::Cases(e.to_string()))?;
        cases.extend(parsed);
    }
    let mut llm_settings = config.dialogue.llm.clone();
    if let Some(u) = &eval.base_url {
        llm_settings.base_url = u.clone();
    }
    if let Some(m) = &eval.model {
        llm_settings.model = m.clone();
    }
    let backend = match eval.backend {
        Some(cli::EvalBackend::Offline) => config::DialogueBackend::Offline,
        Some(cli::EvalBackend::Openai) => config::DialogueBackend::Openai,
        None => config.dialogue.backend,
    };
    let report = match backend {
        config::DialogueBackend::Offline => cobuild_dialogue::eval::run_cases(&site, &cases),
        config::DialogueBackend::Openai => {
            let client = cobuild_dialogue::llm::LlmClient::new(llm_settings, None, |k| {
                std::env::var(k).ok()
            })
            .map_err(|e| StartError::Cases(e.to_string()))?;
            let prompt = cobuild_dialogue::prompt::DEFAULT_PROMPT;
            cobuild_dialogue::eval::run_cases_with(
                &site,
                &cases,
                cobuild_dialogue::eval::EvalBackend::Llm {
                    client: &client,
                    prompt,
                },
            )
        }
    };
    if eval.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).expect("report serialises")
        );
    } else {
        print!("{}", report.table());
    }
    Ok(if report.all_passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// `cobuild transcript`: the conversation saved in this site's journal.
fn run_transcript(args: &RunArgs, t: &cli::TranscriptArgs) -> Result<ExitCode, StartError> {
    let config = Config::load(args, |k| std::env::var(k).ok())?;
    let site = load_site(&config)?;
    let journal = Journal::open(config.journal_path(site.name()), &site)?;
    let messages = journal.messages()?;
    match t.format {
        cli::TranscriptFormat::Markdown => print!(
            "{}",
            cobuild_dialogue::transcript::to_markdown(site.name(), &messages)
        ),
        cli::TranscriptFormat::Jsonl => {
            print!("{}", cobuild_dialogue::transcript::to_jsonl(&messages))
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The `cobuild` binary's entry point.
pub fn main_with(cli: Cli) -> ExitCode {
    let result = match &cli.command {
        None | Some(Command::Run) => run(&cli.run),
        Some(Command::Eval(eval)) => run_eval(&cli.run, eval),
        Some(Command::Transcript(t)) => run_transcript(&cli.run, t),
        Some(Command::Bim(cli::BimCommand::Inspect { file, json })) => {
            bim_cli::inspect(file, *json)
        }
        Some(Command::Bim(cli::BimCommand::Generate(g))) => bim_cli::generate_site(g),
        Some(Command::Config) => Config::load(&cli.run, |k| std::env::var(k).ok())
            .map_err(StartError::from)
            .map(|c| {
                print!("{}", toml::to_string_pretty(&c).expect("config serialises"));
                ExitCode::SUCCESS
            }),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("cobuild: {e}");
            ExitCode::from(2)
        }
    }
}
