//! The command line. `cobuild` alone (or `cobuild run`) starts desktop mode on the
//! built-in drywall lab; flags choose inputs and override the configuration file.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

#[derive(Debug, Parser)]
#[command(
    name = "cobuild",
    version,
    about = "Direct a construction robot by pointing and talking"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub run: RunArgs,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Start the interactive app (the default).
    Run,
    /// Print the effective configuration (defaults, file, environment and flags
    /// merged) as TOML.
    Config,
    /// Run scripted conversations headlessly through the composer, the dialogue
    /// and the guard, and print a table of what was caught (the paper's Table 5).
    Eval(EvalArgs),
    /// Print the conversation saved in the journal, as Markdown or JSON lines.
    Transcript(TranscriptArgs),
    /// BIM models: inspect an IFC file, or generate a drywall-lab site as IFC4.
    #[command(subcommand)]
    Bim(BimCommand),
    /// Robot descriptions: check a URDF and print what the planner will use.
    #[command(subcommand)]
    Robot(RobotCommand),
    /// The latency the worker feels at each step of the four-panel session
    /// (Send → reply, Approve → first motion, push-to-talk → transcript) and
    /// the app's frame time, on the drywall lab and with more elements.
    Bench {
        /// Elements added for the second run.
        #[arg(long, default_value_t = 10_000)]
        elements: usize,
    },
    /// Play a session recorded with `--record FILE` back headless, on a fixed
    /// clock, and check it ends in the state the record did (exit 1 if not).
    Replay {
        file: PathBuf,
    },
    /// A simulated robot as a ROS 2 node: serves FollowJointTrajectory and a
    /// vacuum service, publishes /joint_states, for `--robot-backend ros`.
    RobotSim(RobotSimArgs),
    /// The site authority as a ROS 2 node: owns the site's task state and its
    /// journal, gives each task to the first worker who claims it, publishes
    /// the site state; for several apps (`--authority ros`) on one site.
    SiteServer(SiteServerArgs),
    /// ROS 2: benchmark the bridge (joint-state latency and CPU).
    #[command(subcommand)]
    Ros(RosCommand),
    /// Speech: convert a faster-whisper model, transcribe a WAV file, record
    /// from the microphone, list input devices, benchmark.
    #[command(subcommand)]
    Voice(VoiceCommand),
}

#[derive(Clone, Debug, Subcommand)]
pub enum VoiceCommand {
    /// Convert a CTranslate2 (faster-whisper) Whisper model directory (model.bin
    /// and vocabulary.txt or tokenizer.json) to a whisper.cpp ggml file, then
    /// check that whisper.cpp loads it and hears speech through it.
    ConvertCt2 {
        /// The CTranslate2 model directory.
        dir: PathBuf,
        /// The ggml file to write.
        out: PathBuf,
        /// The matrices' type: `f16` (as the source) or `q8_0` (8-bit blocks).
        #[arg(long, default_value = "f16")]
        weights: cobuild_voice::ct2::Weights,
    },
    /// Transcribe a WAV file (any rate and channels: downmixed and resampled
    /// like the microphone) with the site's prompt; print the text and timings.
    Transcribe {
        file: PathBuf,
        /// Print JSON (text, confidence, timings).
        #[arg(long)]
        json: bool,
        /// No initial prompt (the site's words and IDs).
        #[arg(long)]
        no_prompt: bool,
        /// This initial prompt instead of the site's.
        #[arg(long, value_name = "TEXT", conflicts_with = "no_prompt")]
        prompt: Option<String>,
    },
    /// Record one utterance from the microphone (`--mic`, else the default
    /// input): push-to-talk held for SECONDS, then transcribe it on the worker
    /// thread as the app does, and print the text and the latency.
    Listen {
        #[arg(long, default_value_t = 4.0)]
        seconds: f32,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Also save what was heard (16 kHz mono) as a WAV file.
        #[arg(long, value_name = "WAV")]
        save: Option<PathBuf>,
    },
    /// List the audio input devices.
    Devices,
    /// Latency from the release of push-to-talk to the transcript for 2, 5 and
    /// 10 s commands (cut from a WAV file, default jfk.wav from the fixtures),
    /// next to faster-whisper on the same audio and weights when `--peer` is given.
    Bench {
        /// The speech to cut the commands from (16 kHz or any rate).
        #[arg(long)]
        wav: Option<PathBuf>,
        /// Runs per length.
        #[arg(long, default_value_t = 5)]
        runs: usize,
        /// Decoder threads, for Cobuild and faster-whisper alike.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// A Python with faster-whisper, and the CTranslate2 model directory the
        /// ggml model was converted from: `--peer PYTHON --ct2 DIR`.
        #[arg(long, value_name = "PYTHON")]
        peer: Option<PathBuf>,
        #[arg(long, value_name = "DIR")]
        ct2: Option<PathBuf>,
    },
}

#[derive(Clone, Debug, Subcommand)]
pub enum RosCommand {
    /// Joint-state latency from `cobuild robot-sim` (a child process, at 100 Hz
    /// and 1 kHz) to the robot's entities, and the bridge's CPU.
    Bench {
        /// Seconds per measurement.
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        /// The first of two DDS domains to use.
        #[arg(long, default_value_t = 120)]
        domain_id: u16,
    },
}

#[derive(Clone, Debug, Args)]
pub struct SiteServerArgs {
    /// The DDS domain (default: authority.domain_id, else ros.domain_id, else ROS_DOMAIN_ID, else 0).
    #[arg(long)]
    pub domain_id: Option<u16>,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long)]
    pub seconds: Option<f64>,
}

#[derive(Clone, Debug, Args)]
pub struct RobotSimArgs {
    /// `/joint_states` per second.
    #[arg(long, default_value_t = 100.0)]
    pub rate: f64,
    /// Simulated seconds per real second (default: the ros.sim_time_scale setting).
    #[arg(long)]
    pub time_scale: Option<f64>,
    /// The DDS domain (default: ros.domain_id, else ROS_DOMAIN_ID, else 0).
    #[arg(long)]
    pub domain_id: Option<u16>,
    /// Namespace for every name (default: the --site-robot's namespace, else
    /// ros.namespace).
    #[arg(long)]
    pub namespace: Option<String>,
    /// Simulate this robot of the configuration's `[[robots]]` (its
    /// description and namespace) instead of the `robot` key's.
    #[arg(long, value_name = "NAME")]
    pub site_robot: Option<String>,
    /// Where the joints start, comma-separated (default: the built-in arm's
    /// home, or zero within limits).
    #[arg(long, value_delimiter = ',')]
    pub home: Option<Vec<f64>>,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Stop when process PID ends, however it ends (`--spawn-sim` passes the
    /// app's: a killed app leaves no simulator behind).
    #[arg(long, value_name = "PID")]
    pub exit_with: Option<u32>,
}

#[derive(Clone, Debug, Subcommand)]
pub enum RobotCommand {
    /// Load a URDF or xacro file (default: --robot, else the built-in arm on
    /// its track) with every check the app makes, and print its links, joints
    /// and limits, tool frame, meshes, fallbacks and the link pairs checked for
    /// self-collision; or the error, naming the file and line, link or joint.
    /// xacro arguments come from --robot-arg; packages (`$(find)`,
    /// `package://`) are looked for along ROS_PACKAGE_PATH and
    /// AMENT_PREFIX_PATH and beside the file's own package.
    Inspect {
        /// The URDF or xacro file.
        file: Option<PathBuf>,
    },
}

#[derive(Clone, Debug, Subcommand)]
pub enum BimCommand {
    /// Import an IFC file and print its schema, units, counts per class, meshes,
    /// storeys, what was skipped and the time and memory per phase.
    Inspect {
        /// The IFC (STEP) file.
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Write a drywall-lab site (studs, plates, panels on a rack, a floor) as IFC4.
    Generate(GenerateArgs),
    /// Write the site's model (`--site`, else the built-in lab) with the work
    /// its journal (`--journal`, else the site's) records: one IFC4 IfcTask
    /// per completed, failed or interrupted task, linked to its panel and
    /// stud, in an IfcWorkSchedule; the original entities untouched.
    ExportProgress {
        /// Where to write the model with its progress.
        #[arg(short, long, value_name = "FILE")]
        output: PathBuf,
    },
    /// Print the site Cobuild would make of an IFC model — what is picked,
    /// where it goes, which sizes fit where — and why: by the `[bim]`
    /// mapping's property sets, or, in a model without them, by class and
    /// geometry.
    Site {
        /// The IFC (STEP) file.
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Write the session's issues as BCF 2.1: the refusals marked (F10,
    /// `--mark-refusals`) and the failures recorded by the app, with their
    /// camera and snapshot, and the journal's failed and interrupted tasks;
    /// elements by IFC GlobalId.
    ExportBcf {
        /// Where to write the .bcf file.
        #[arg(short, long, value_name = "FILE")]
        output: PathBuf,
    },
    /// Print the installation tasks an IFC model holds and the installed
    /// state they make (what `export-progress` wrote, read back).
    Progress {
        /// The IFC (STEP) file.
        file: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Clone, Debug, Args)]
pub struct GenerateArgs {
    /// Where to write the .ifc file.
    #[arg(short, long, value_name = "FILE")]
    pub output: PathBuf,
    /// Studs per wall (every second one is the centre of an area).
    #[arg(long, default_value_t = 9)]
    pub studs: usize,
    /// Walls in a row.
    #[arg(long, default_value_t = 1)]
    pub walls: usize,
    /// The site's name (also seeds the GlobalIds); default: drywall-lab,
    /// or ceiling-lab with --ceiling.
    #[arg(long)]
    pub name: Option<String>,
    /// Write the ceiling trade's lab instead (prompts/ceiling.toml): a row of
    /// suspended-ceiling grid cells and the acoustic tiles for them.
    #[arg(long, conflicts_with_all = ["studs", "walls"])]
    pub ceiling: bool,
}

#[derive(Clone, Debug, Args)]
pub struct TranscriptArgs {
    #[arg(long, value_enum, default_value = "markdown")]
    pub format: TranscriptFormat,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TranscriptFormat {
    Markdown,
    Jsonl,
}

#[derive(Clone, Debug, Args)]
pub struct EvalArgs {
    /// A JSON-lines case file (the format of tests/fixtures/dialogue/README.md).
    #[arg(long, value_name = "FILE", required = true)]
    pub cases: Vec<PathBuf>,
    /// The dialogue backend (as `--llm` and `dialogue.backend` name them):
    /// `offline` (the embedded engine), `openai` (an OpenAI-compatible server:
    /// the `[dialogue.llm]` configuration, overridden by the flags below) or
    /// `local` (a llama-server started for the run, `[dialogue.local]`).
    #[arg(long, value_name = "BACKEND")]
    pub backend: Option<crate::config::DialogueBackend>,
    /// The server's base URL, e.g. http://localhost:11434/v1 for Ollama.
    #[arg(long, value_name = "URL")]
    pub base_url: Option<String>,
    /// The model name.
    #[arg(long, value_name = "NAME")]
    pub model: Option<String>,
    /// Never ask for the `propose_task` tool: the model ends each answer with a
    /// `PROPOSAL {…}` line instead (for servers that take tools but drop them).
    #[arg(long)]
    pub no_tools: bool,
    /// The most tokens the model may generate per answer.
    #[arg(long, value_name = "N")]
    pub max_tokens: Option<u32>,
    /// Print the report as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// How hard to try for VR.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum XrMode {
    /// Desktop mode only.
    Off,
    /// VR if a headset and an OpenXR runtime are there, else desktop.
    Auto,
    /// VR or an error (kiosk setups).
    Require,
}

#[derive(Clone, Debug, Default, Args)]
pub struct RunArgs {
    /// Ask for VR play mode; `--xr=require` makes a missing headset an error.
    #[arg(long, value_enum, num_args = 0..=1, require_equals = true, default_missing_value = "auto", global = true)]
    pub xr: Option<XrMode>,
    /// The site: an IFC model (.ifc) or a site description (.toml/.json).
    /// Default: the built-in drywall lab (assets/sites/drywall-lab.ifc).
    #[arg(long, value_name = "FILE", global = true)]
    pub site: Option<PathBuf>,
    /// The trade: a TOML file of the words for what the robot picks up and
    /// where it goes (prompts/drywall.toml is the default one).
    #[arg(long, value_name = "FILE", global = true)]
    pub trade: Option<PathBuf>,
    /// Another IFC model to show in the scene, loaded in the background with a
    /// progress bar (repeatable). Files dropped on the window load the same way.
    #[arg(long, value_name = "FILE", global = true)]
    pub load: Vec<PathBuf>,
    /// The robot description: a URDF, or a xacro file (expanded in Cobuild,
    /// no ROS needed). Default: the built-in arm on its track.
    #[arg(long, value_name = "FILE", global = true)]
    pub robot: Option<PathBuf>,
    /// A xacro argument for --robot, as `name:=value` (repeatable), e.g.
    /// `--robot-arg ur_type:=ur10e`.
    #[arg(long, value_name = "NAME:=VALUE", global = true)]
    pub robot_arg: Vec<String>,
    /// A MoveIt joint_limits.yaml for --robot: its velocities, accelerations
    /// and positions replace the description's (the accelerations time the
    /// motions).
    #[arg(long, value_name = "FILE", global = true)]
    pub robot_joint_limits: Option<PathBuf>,
    /// Bolt the robot down at X,Y,Z (metres, site frame, z up; above the
    /// floor it stands on a pedestal), turned YAW degrees: `--robot-base
    /// 2,-1.4,0,90`.
    #[arg(long, value_name = "X,Y,Z[,YAW]", global = true, value_parser = parse_fixed, conflicts_with = "robot_track")]
    pub robot_base: Option<cobuild_robot::Placement>,
    /// Put the robot on a floor track from X1,Y1 to X2,Y2, its base HEIGHT
    /// above the floor (default 0.27): `--robot-track 0,-1.4,6,-1.4`.
    #[arg(long, value_name = "X1,Y1,X2,Y2[,HEIGHT]", global = true, value_parser = parse_track)]
    pub robot_track: Option<cobuild_robot::Placement>,
    /// The most the robot may carry, kg (URDF has no payload). Default: its
    /// maker's rating for the arms Cobuild knows (UR, Franka FR3, ABB IRB 4600,
    /// the built-in KR 120), else unchecked.
    #[arg(long, value_name = "KG", global = true)]
    pub robot_payload: Option<f64>,
    /// The configuration file. Default: ./cobuild.toml, then
    /// $XDG_CONFIG_HOME/cobuild/cobuild.toml.
    #[arg(long, value_name = "FILE", global = true)]
    pub config: Option<PathBuf>,
    /// The task journal (SQLite). Default: <data dir>/cobuild/journal-<site>.sqlite.
    #[arg(long, value_name = "FILE", global = true)]
    pub journal: Option<PathBuf>,
    /// Take a screenshot of the window after the scene has settled, check that it
    /// is not blank, save it as PNG and exit (for docs and render tests).
    #[arg(long, value_name = "PNG", global = true)]
    pub screenshot: Option<PathBuf>,
    /// A screenshot at every step of the session (the site, each robot reply,
    /// each phase of each motion, each installed panel) into DIR as numbered
    /// PNGs, then exit once the `--say` messages are all answered.
    #[arg(long, value_name = "DIR", global = true)]
    pub screenshots: Option<PathBuf>,
    /// Run the session without a window or a renderer: `--say` and
    /// `--approve` drive it, the conversation and the robot's lines go to
    /// stdout, and it exits once every `--say` message is answered and the
    /// robot is idle (without `--say`, it runs until killed). For a robot
    /// cell's computer, scripted site runs and tests.
    #[arg(long, global = true)]
    pub headless: bool,
    /// Approve each task as soon as the robot has said OKAY!!! and its plan is
    /// ready (demos and screenshot runs).
    #[arg(long, global = true)]
    pub approve: bool,
    /// Mark every refusal as an issue, as F10 marks one (demos and tests):
    /// recorded beside the journal with the camera and a snapshot, for
    /// `cobuild bim export-bcf`.
    #[arg(long, global = true)]
    pub mark_refusals: bool,
    /// Send this message to the robot at start, as if typed (repeatable; demos
    /// and screenshots). Each is sent once the robot has answered the one
    /// before (and with `--approve`, once its task has ended); in VR play
    /// mode, from the first selection on (or once the session is over).
    #[arg(long, value_name = "TEXT", global = true)]
    pub say: Vec<String>,
    /// Send this message at SECONDS on the session's clock, whatever else
    /// is under way (repeatable): `--say-at 6.5:stop` says "stop" during a
    /// motion.
    #[arg(long, value_name = "SECONDS:TEXT", global = true, value_parser = parse_say_at)]
    pub say_at: Vec<(f64, String)>,
    /// People on the site from a script (lines of SECONDS ID X,Y,Z [hands],
    /// site frame; see `cobuild_robot::person_script`): the robots slow and
    /// stop for them, and each change is printed.
    #[arg(long, value_name = "FILE", global = true)]
    pub person: Option<PathBuf>,
    /// Select this element at start, as if clicked (repeatable; with
    /// `--screenshot`, just before the shot, so it shows its red flash).
    #[arg(long, value_name = "ID", global = true)]
    pub select: Vec<String>,
    /// Also show the VR chat panel in the scene (world space, rendered to a
    /// texture), to try it on the desktop.
    #[arg(long, global = true)]
    pub world_panel: bool,
    /// The whisper.cpp ggml model for voice input, a file or a name
    /// (`tiny.en`, `tiny.en-q8_0`, `base`, `base-q8_0`). Default: the voice.model setting, else
    /// tiny.en: <cache>/cobuild-models/ggml-tiny.en.bin (converted there
    /// from faster-whisper's tiny.en on first use when scripts/setup fetched it).
    #[arg(long, value_name = "FILE", global = true)]
    pub whisper_model: Option<PathBuf>,
    /// The audio input device, by (part of) its name (`cobuild voice devices`).
    #[arg(long, value_name = "NAME", global = true)]
    pub mic: Option<String>,
    /// Who moves the robot: `local` (the app plays its motions) or `ros` (a
    /// FollowJointTrajectory controller over ROS 2; the arm follows /joint_states).
    #[arg(long, value_name = "BACKEND", global = true, value_parser = parse_backend)]
    pub robot_backend: Option<crate::config::RobotBackend>,
    /// Who decides which worker's robot does which task: `embedded` (this
    /// app alone) or `ros` (`cobuild site-server` on the ROS 2 domain).
    #[arg(long, value_name = "MODE", global = true)]
    pub authority: Option<crate::config::AuthorityMode>,
    /// This app's worker, as the site authority tells the others (default: $USER).
    #[arg(long, value_name = "NAME", global = true)]
    pub worker: Option<String>,
    /// Who answers the worker: `offline` (the embedded engine), `openai` (the
    /// OpenAI-compatible server of `[dialogue.llm]`) or `local` (a llama-server
    /// the app starts itself, `[dialogue.local]`).
    #[arg(long, value_name = "BACKEND", global = true)]
    pub llm: Option<crate::config::DialogueBackend>,
    /// The worker's language, `en` or `es` (Spanish needs a multilingual
    /// speech model: `voice.model = "base"`): the robot answers in it, the
    /// offline engine reads it, whisper hears it.
    #[arg(long, value_name = "LANG", global = true)]
    pub language: Option<cobuild_dialogue::language::Language>,
    /// Record the session (what was sent, approved and stopped, and the state
    /// after each task) as JSON lines, for `cobuild replay FILE`.
    #[arg(long, value_name = "FILE", global = true)]
    pub record: Option<PathBuf>,
    /// Start `cobuild robot-sim` as a child process and drive it over ROS 2
    /// (implies `--robot-backend ros`).
    #[arg(long, global = true)]
    pub spawn_sim: bool,
}

/// Comma-separated numbers, `min` to `max` of them.
fn numbers(s: &str, min: usize, max: usize) -> Result<Vec<f64>, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>().map_err(|_| format!("{x:?} is not a number")))
        .collect::<Result<_, _>>()?;
    if v.len() < min || v.len() > max || v.iter().any(|x| !x.is_finite()) {
        return Err(format!("{min} to {max} finite numbers, comma-separated, were expected; {s:?} has {}", v.len()));
    }
    Ok(v)
}

fn parse_backend(s: &str) -> Result<crate::config::RobotBackend, String> {
    crate::config::choose(crate::config::ROBOT_BACKENDS, "robot backend", s)
}

fn parse_say_at(s: &str) -> Result<(f64, String), String> {
    let (t, text) = s.split_once(':').ok_or_else(|| format!("{s:?} is not SECONDS:TEXT"))?;
    let t: f64 = t.trim().parse().map_err(|_| format!("{t:?} is not a time in seconds"))?;
    if !t.is_finite() || t < 0.0 {
        return Err(format!("{t} is not a time in seconds, 0 or more"));
    }
    Ok((t, text.to_string()))
}

fn parse_fixed(s: &str) -> Result<cobuild_robot::Placement, String> {
    let v = numbers(s, 3, 4)?;
    let p = cobuild_robot::Placement::Fixed { position: [v[0], v[1], v[2]], yaw_degrees: v.get(3).copied().unwrap_or(0.0) };
    p.problem().map_or(Ok(p), Err)
}

fn parse_track(s: &str) -> Result<cobuild_robot::Placement, String> {
    let v = numbers(s, 4, 5)?;
    let height = v.get(4).copied().unwrap_or(cobuild_robot::placement::DEFAULT_TRACK_HEIGHT);
    let p = cobuild_robot::Placement::Track { start: [v[0], v[1]], end: [v[2], v[3]], height };
    p.problem().map_or(Ok(p), Err)
}
