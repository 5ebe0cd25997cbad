//! The `--zenoh-*` command-line options, one set for every softmesh binary
//! (`softmesh-edge`, `softmesh-fusion` and every mesh-facing `softmesh`
//! subcommand), so each says the same thing the same way.

use std::path::PathBuf;

use clap::Args;

use crate::{ZenohMode, ZenohSettings};

/// How to reach the mesh over Zenoh, from the command line. Given options
/// override a config file's `[zenoh]` table: the mode and the config file
/// replace it, endpoints are added to it, scouting can only be turned on.
#[derive(Debug, Clone, Default, PartialEq, Eq, Args)]
pub struct ZenohArgs {
    /// Zenoh mode: peer (the default), client or router.
    #[arg(long = "zenoh-mode", value_name = "MODE", global = true)]
    pub mode: Option<ZenohMode>,
    /// Zenoh endpoint to connect to (repeatable), e.g. tcp/192.168.1.20:7447
    /// (a router or a peer).
    #[arg(long = "zenoh-connect", value_name = "ENDPOINT", global = true)]
    pub connect: Vec<String>,
    /// Zenoh endpoint to listen on (repeatable), e.g. tcp/0.0.0.0:7447.
    #[arg(long = "zenoh-listen", value_name = "ENDPOINT", global = true)]
    pub listen: Vec<String>,
    /// Enable Zenoh multicast scouting, to find peers on the LAN without
    /// endpoints (off by default).
    #[arg(long = "zenoh-scouting", global = true)]
    pub scouting: bool,
    /// A Zenoh JSON5 config file for everything else; the options above
    /// override it.
    #[arg(long = "zenoh-config", value_name = "FILE", global = true)]
    pub config_file: Option<PathBuf>,
}

impl ZenohArgs {
    /// Applies the options given over `settings` (a config file's).
    pub fn apply_to(&self, settings: &mut ZenohSettings) {
        if let Some(mode) = self.mode {
            settings.mode = mode;
        }
        settings.connect.extend(self.connect.iter().cloned());
        settings.listen.extend(self.listen.iter().cloned());
        settings.multicast_scouting |= self.scouting;
        if let Some(file) = &self.config_file {
            settings.config_file = Some(file.clone());
        }
    }

    /// The settings the options alone describe (no config file).
    pub fn settings(&self) -> ZenohSettings {
        let mut settings = ZenohSettings::default();
        self.apply_to(&mut settings);
        settings
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        zenoh: ZenohArgs,
    }

    #[test]
    fn given_options_override_the_config_and_add_endpoints() {
        let cli = Cli::try_parse_from([
            "x",
            "--zenoh-mode",
            "client",
            "--zenoh-connect",
            "tcp/10.0.0.2:7447",
            "--zenoh-scouting",
            "--zenoh-config",
            "z.json5",
        ])
        .unwrap();
        let mut settings = ZenohSettings {
            connect: vec!["tcp/10.0.0.1:7447".into()],
            listen: vec!["tcp/0.0.0.0:7447".into()],
            ..ZenohSettings::default()
        };
        cli.zenoh.apply_to(&mut settings);
        assert_eq!(settings.mode, ZenohMode::Client);
        assert_eq!(settings.connect, ["tcp/10.0.0.1:7447", "tcp/10.0.0.2:7447"]);
        assert_eq!(settings.listen, ["tcp/0.0.0.0:7447"]);
        assert!(settings.multicast_scouting);
        assert_eq!(settings.config_file, Some(PathBuf::from("z.json5")));
    }

    #[test]
    fn no_options_leave_the_config_as_it_is() {
        let cli = Cli::try_parse_from(["x"]).unwrap();
        let config = ZenohSettings {
            mode: ZenohMode::Router,
            multicast_scouting: true,
            ..ZenohSettings::default()
        };
        let mut settings = config.clone();
        cli.zenoh.apply_to(&mut settings);
        assert_eq!(settings, config);
    }
}
