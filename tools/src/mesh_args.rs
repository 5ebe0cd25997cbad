//! Command-line options every mesh-facing subcommand shares: how to reach
//! the mesh over Zenoh.

use clap::Args;
use softmesh_schema::mesh::{choose_domain, DOMAIN_ENV};
use softmesh_schema::Mesh;
use softmesh_transport::{Discovery, ZenohArgs, ZenohSettings, ZenohTransport};

use crate::ToolError;

/// How long a command waits for an endpoint given with `--zenoh-connect`
/// to answer before it fails (rather than report "0 messages").
pub const CONNECT_WAIT: std::time::Duration = std::time::Duration::from_secs(10);

/// How to reach a softmesh mesh.
#[derive(Debug, Clone, Args)]
pub struct MeshArgs {
    /// Site segment of the keys.
    #[arg(long, default_value = "lab", global = true)]
    pub site: String,
    /// Domain of the mesh [default: $SOFTMESH_DOMAIN, else none]: with one,
    /// the keys are softmesh.<domain>/<site>/...
    #[arg(long, global = true)]
    pub domain: Option<String>,
    /// How to reach it over Zenoh. An endpoint that cannot be an address
    /// (`tcp/999.1.1.1:7447`) is refused (exit 2); with `--zenoh-connect`
    /// the command fails (exit 1) if no endpoint answers within 10 s.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

impl MeshArgs {
    /// The mesh these options name: `--site`, and `--domain` else
    /// `$SOFTMESH_DOMAIN`.
    pub fn mesh(&self) -> Result<Mesh, ToolError> {
        let env = std::env::var(DOMAIN_ENV).ok();
        let domain = choose_domain(self.domain.as_deref(), None, env.as_deref());
        Mesh::new(&self.site, domain).map_err(|e| ToolError::Usage(e.to_string()))
    }

    /// The Zenoh settings these options describe.
    pub fn settings(&self) -> ZenohSettings {
        self.zenoh.settings()
    }

    /// Opens a Zenoh session on the mesh.
    pub fn open(&self) -> Result<ZenohTransport, ToolError> {
        let z = &self.zenoh;
        if z.connect.is_empty() && z.listen.is_empty() && !z.scouting && z.config_file.is_none() {
            return Err(ToolError::Usage(
                "no way to reach the mesh: pass --zenoh-connect ENDPOINT (e.g. tcp/127.0.0.1:7447), \
                 --zenoh-scouting, or --zenoh-config FILE"
                    .into(),
            ));
        }
        self.settings()
            .check_endpoints()
            .map_err(|e| ToolError::Usage(e.to_string()))?;
        let zenoh = ZenohTransport::open(&self.settings())?;
        if !z.connect.is_empty() && !zenoh.wait_for_link(CONNECT_WAIT) {
            return Err(ToolError::Unreachable {
                endpoints: z.connect.join(", "),
                waited_s: CONNECT_WAIT.as_secs_f64(),
            });
        }
        Ok(zenoh)
    }
}
