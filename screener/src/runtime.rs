//! Locating ONNX Runtime. `ort` loads it dynamically; we look, in order, at `ORT_DYLIB_PATH`,
//! then the cache (`$KESTREL_CACHE_DIR`, else `$XDG_CACHE_HOME/kestrel`, else
//! `~/.cache/kestrel`), and otherwise fetch the library once from the PyPI wheel
//! `onnxruntime==1.31.1` (checked against the SHA-256 in PyPI's index) into the cache. So a fresh clone needs
//! no manual step, and an offline machine can point `ORT_DYLIB_PATH` at its own copy.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use sha2::{Digest, Sha256};

use crate::ScreenerError;

/// The ONNX Runtime release `ort` 2.0.0-rc.15 is built against.
pub const ORT_VERSION: &str = "1.31.1";

static ENVIRONMENT: OnceLock<ort::environment::Environment> = OnceLock::new();
static INIT: Mutex<()> = Mutex::new(());

/// The process's ONNX Runtime environment, loading (and if need be fetching) the library on
/// first use. `ort` allows one environment per process; every session shares it.
pub fn environment() -> Result<&'static ort::environment::Environment, ScreenerError> {
    if let Some(env) = ENVIRONMENT.get() {
        return Ok(env);
    }
    let _guard = INIT.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(env) = ENVIRONMENT.get() {
        return Ok(env);
    }
    let path = library_path()?;
    let builder = ort::init_from(&path)
        .map_err(|e| ScreenerError::Runtime(format!("loading ONNX Runtime from {}: {e}", path.display())))?;
    let env = builder
        .with_name("kestrel")
        .build()
        .map_err(|e| ScreenerError::Runtime(format!("starting ONNX Runtime from {}: {e}", path.display())))?;
    Ok(ENVIRONMENT.get_or_init(|| env))
}

/// The library file to load: `ORT_DYLIB_PATH`, the cached copy, or a freshly fetched one.
pub fn library_path() -> Result<PathBuf, ScreenerError> {
    if let Some(p) = std::env::var_os("ORT_DYLIB_PATH") {
        let p = PathBuf::from(p);
        if !p.is_file() {
            return Err(ScreenerError::Runtime(format!("ORT_DYLIB_PATH={} is not a file", p.display())));
        }
        return Ok(p);
    }
    let dir = cache_dir()?.join(format!("onnxruntime-{ORT_VERSION}"));
    let lib = dir.join(library_name());
    if lib.is_file() {
        return Ok(lib);
    }
    fetch(&dir, &lib)?;
    Ok(lib)
}

fn library_name() -> String {
    format!("libonnxruntime.so.{ORT_VERSION}")
}

fn cache_dir() -> Result<PathBuf, ScreenerError> {
    kestrel_assets::cache_dir().ok_or_else(|| {
        ScreenerError::Runtime("no cache folder for ONNX Runtime: set ORT_DYLIB_PATH, KESTREL_CACHE_DIR or HOME".into())
    })
}

/// The wheel tag for this machine.
fn platform_tag() -> Result<&'static str, ScreenerError> {
    match (std::env::consts::OS, std::env::consts::ARCH) {
        ("linux", "x86_64") => Ok("manylinux"),
        ("linux", "aarch64") => Ok("manylinux"),
        (os, arch) => Err(ScreenerError::Runtime(format!(
            "no ONNX Runtime wheel is fetched for {os}/{arch}; set ORT_DYLIB_PATH to libonnxruntime {ORT_VERSION}"
        ))),
    }
}

fn fetch(dir: &Path, lib: &Path) -> Result<(), ScreenerError> {
    let fail = |what: &str, e: &dyn std::fmt::Display| {
        ScreenerError::Runtime(format!(
            "fetching ONNX Runtime {ORT_VERSION} from PyPI failed ({what}: {e}); set ORT_DYLIB_PATH to a local libonnxruntime.so.{ORT_VERSION}"
        ))
    };
    let tag = platform_tag()?;
    let arch = std::env::consts::ARCH;
    tracing::info!("fetching ONNX Runtime {ORT_VERSION} from PyPI into {}", dir.display());
    // The platform's roots (SSL_CERT_FILE, /etc/ssl), so a TLS-intercepting proxy with its own CA works.
    let agent: ureq::Agent = ureq::Agent::config_builder()
        .tls_config(ureq::tls::TlsConfig::builder().root_certs(ureq::tls::RootCerts::PlatformVerifier).build())
        .build()
        .into();
    // PyPI's JSON simple index (PEP 691): every file of the project with its SHA-256.
    let text = agent
        .get("https://pypi.org/simple/onnxruntime/")
        .header("Accept", "application/vnd.pypi.simple.v1+json")
        .call()
        .map_err(|e| fail("release index", &e))?
        .body_mut()
        .with_config()
        .limit(64 * 1024 * 1024)
        .read_to_string()
        .map_err(|e| fail("release index", &e))?;
    let index: serde_json::Value = serde_json::from_str(&text).map_err(|e| fail("release index", &e))?;
    let prefix = format!("onnxruntime-{ORT_VERSION}-");
    let wheel = index["files"]
        .as_array()
        .into_iter()
        .flatten()
        .find(|u| {
            let name = u["filename"].as_str().unwrap_or("");
            name.starts_with(&prefix) && name.ends_with(".whl") && name.contains(tag) && name.contains(arch)
        })
        .ok_or_else(|| fail("release index", &format!("no {tag} {arch} wheel of {ORT_VERSION} listed")))?;
    let url = wheel["url"].as_str().ok_or_else(|| fail("release index", &"wheel without url"))?;
    let sha = wheel["hashes"]["sha256"].as_str().ok_or_else(|| fail("release index", &"wheel without sha256"))?;
    let mut bytes = Vec::new();
    agent
        .get(url)
        .call()
        .map_err(|e| fail("wheel", &e))?
        .into_body()
        .into_reader()
        .read_to_end(&mut bytes)
        .map_err(|e| fail("wheel", &e))?;
    let got = Sha256::digest(&bytes).iter().map(|b| format!("{b:02x}")).collect::<String>();
    if got != sha {
        return Err(fail("wheel", &format!("sha256 {got}, PyPI says {sha}")));
    }
    let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes)).map_err(|e| fail("wheel", &e))?;
    let member = format!("onnxruntime/capi/{}", library_name());
    let mut entry = archive.by_name(&member).map_err(|e| fail(&member, &e))?;
    let mut so = Vec::new();
    entry.read_to_end(&mut so).map_err(|e| fail(&member, &e))?;
    std::fs::create_dir_all(dir).map_err(|e| fail("cache", &e))?;
    // Write beside and rename, so a concurrent or interrupted fetch never leaves half a library.
    let tmp = dir.join(format!(".{}.{}", library_name(), std::process::id()));
    let mut f = std::fs::File::create(&tmp).map_err(|e| fail("cache", &e))?;
    f.write_all(&so).map_err(|e| fail("cache", &e))?;
    f.sync_all().map_err(|e| fail("cache", &e))?;
    std::fs::rename(&tmp, lib).map_err(|e| fail("cache", &e))?;
    Ok(())
}
