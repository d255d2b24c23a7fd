//! What is checked before any work, so that a run that cannot succeed
//! fails at once rather than after the render: the memory the picture
//! needs, and that no output is one of the scene's inputs.

use std::path::{Path, PathBuf};

use super::UsageError;

/// Refuses a render that would need more memory than the machine has
/// available now (Linux's MemAvailable; elsewhere nothing is checked), so
/// it fails at once with the figures rather than after minutes, or by
/// being killed.
pub fn check_memory(width: usize, height: usize) -> Result<(), UsageError> {
    memory_verdict(width, height, available_memory())
}

fn memory_verdict(width: usize, height: usize, available: Option<u64>) -> Result<(), UsageError> {
    let needed = crate::render::settings::peak_memory(width, height);
    match available {
        Some(available) if needed > available => Err(UsageError::Memory {
            width,
            height,
            needed,
            available,
        }),
        _ => Ok(()),
    }
}

fn available_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Refuses to write any of `outputs` that is one of `inputs` (the scene,
/// an included file, a colormap, an image, a height field): the same file,
/// whatever the names (compared by device and inode, so links and `./`
/// are seen through). An output that does not exist yet is no input.
pub fn check_not_inputs(outputs: &[PathBuf], inputs: &[PathBuf]) -> Result<(), UsageError> {
    // Each input is looked up once, however many frames are checked.
    let ids: Vec<_> = inputs
        .iter()
        .filter_map(|i| Some((file_id(i)?, i)))
        .collect();
    for output in outputs {
        let Some(out) = file_id(output) else {
            continue;
        };
        if let Some((_, input)) = ids.iter().find(|(id, _)| *id == out) {
            return Err(UsageError::SameFile {
                output: output.clone(),
                input: (*input).clone(),
            });
        }
    }
    Ok(())
}

/// Which file `path` is: (device, inode) where the system has them.
fn file_id(path: &Path) -> Option<(u64, u64)> {
    let m = std::fs::metadata(path).ok()?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        Some((m.dev(), m.ino()))
    }
    #[cfg(not(unix))]
    {
        let _ = m;
        let canon = std::fs::canonicalize(path).ok()?;
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        canon.hash(&mut h);
        Some((0, h.finish()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_render_the_machine_cannot_hold_is_refused_with_the_figures() {
        let gb = 1_000_000_000;
        assert!(memory_verdict(16384, 16384, Some(24 * gb)).is_ok());
        let e = memory_verdict(16384, 16384, Some(8 * gb)).unwrap_err();
        assert!(
            matches!(
                e,
                UsageError::Memory {
                    width: 16384,
                    height: 16384,
                    needed: 13_421_772_800,
                    available
                } if available == 8 * gb
            ),
            "{e:?}"
        );
        let m = e.to_string();
        assert!(
            m.contains("13 GB") && m.contains("50 bytes a pixel") && m.contains("8 GB"),
            "{m}"
        );
        assert!(
            memory_verdict(16384, 16384, None).is_ok(),
            "unknown: not checked"
        );
    }

    #[test]
    fn an_input_is_never_an_output() {
        let dir = std::env::temp_dir().join(format!("rayshade-job-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let scene = dir.join("s.ray");
        let map = dir.join("m.map");
        std::fs::write(&scene, "sphere 1 0 0 0\n").unwrap();
        std::fs::write(&map, "0 0 0\n").unwrap();
        let link = dir.join("link.png");
        let _ = std::fs::remove_file(&link);
        std::fs::hard_link(&map, &link).unwrap();
        let inputs = [scene.clone(), map.clone()];
        let check = |o: &Path| check_not_inputs(&[o.to_path_buf()], &inputs);
        let e = check(&scene).unwrap_err();
        assert!(
            matches!(&e, UsageError::SameFile { output, input } if *output == scene && *input == scene),
            "{e:?}"
        );
        assert!(
            e.to_string().ends_with("it is an input of the scene"),
            "{e}"
        );
        // Another name for the same file (a hard link, a ./ path).
        let e = check(&link).unwrap_err();
        assert!(
            matches!(&e, UsageError::SameFile { output, input } if *output == link && *input == map),
            "{e:?}"
        );
        assert!(
            e.to_string().contains("it is the input") && e.to_string().contains("m.map"),
            "{e}"
        );
        assert!(check(&dir.join(".").join("s.ray")).is_err());
        // A new file, or another existing one, is fine.
        assert!(check(&dir.join("new.png")).is_ok());
        assert!(check(&dir).is_ok());
        // Among several outputs, the one that is an input is found.
        let e = check_not_inputs(&[dir.join("new.png"), map.clone()], &inputs).unwrap_err();
        assert!(
            matches!(&e, UsageError::SameFile { output, .. } if *output == map),
            "{e:?}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
