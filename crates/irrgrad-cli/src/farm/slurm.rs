//! `farm plan --slurm`: the plan as Slurm batch scripts. Each pass is a job array over the
//! tiles; its merge waits for the whole array (`--dependency=afterok`), the next pass's array
//! for the merge, and the assemble job for the last merge. `slurm/submit.sh` submits the chain
//! and prints the assemble job's id.
use super::{FarmError, FarmPlan};
use std::path::Path;

/// `s` quoted for the POSIX shell.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// An sbatch script that runs `irrgrad` with `arguments` (already quoted, may use `$1` and the
/// array index), its log under the job's `logs/`.
fn script(plan: &FarmPlan, dir: &Path, name: &str, arguments: &str) -> String {
    let logs = dir.join("logs");
    format!(
        "#!/bin/sh\n\
         #SBATCH --job-name=irrgrad-{name}\n\
         #SBATCH --output={}/slurm-{name}-%A_%a.log\n\
         #SBATCH --ntasks=1\n\
         # Written by `irrgrad farm plan --slurm`; a step whose output exists exits at once.\n\
         exec {} {arguments}\n",
        logs.display(),
        quote(&plan.executable.display().to_string()),
    )
}

/// Writes `slurm/pass.sbatch`, `merge.sbatch`, `assemble.sbatch` and `submit.sh` under `dir`.
pub fn write_scripts(plan: &FarmPlan, dir: &Path) -> Result<(), FarmError> {
    let slurm = dir.join("slurm");
    let logs = dir.join("logs");
    for d in [&slurm, &logs] {
        std::fs::create_dir_all(d).map_err(|e| super::io_error(d, e))?;
    }
    let job = quote(&dir.display().to_string());
    let files = [
        ("pass.sbatch", script(plan, dir, "pass", &format!("farm pass {job} --pass \"$1\" --tile \"$SLURM_ARRAY_TASK_ID\""))),
        ("merge.sbatch", script(plan, dir, "merge", &format!("farm merge {job} --pass \"$1\""))),
        ("assemble.sbatch", script(plan, dir, "assemble", &format!("farm assemble {job}"))),
        (
            "submit.sh",
            format!(
                "#!/bin/sh\n\
                 # Submits the farm plan in {job} to Slurm: per pass a job array over its {tiles} tiles,\n\
                 # then the pass's merge, each after the previous step succeeded; prints the id of the\n\
                 # assemble job. Extra arguments (e.g. --partition=...) go to every sbatch.\n\
                 set -eu\n\
                 dir={job}\n\
                 dep=\"\"\n\
                 for pass in $(seq 0 {last}); do\n\
                 \x20 array=$(sbatch --parsable \"$@\" $dep --array=0-{last_tile} \"$dir/slurm/pass.sbatch\" \"$pass\")\n\
                 \x20 merge=$(sbatch --parsable \"$@\" --dependency=afterok:${{array%%;*}} \"$dir/slurm/merge.sbatch\" \"$pass\")\n\
                 \x20 dep=\"--dependency=afterok:${{merge%%;*}}\"\n\
                 done\n\
                 assemble=$(sbatch --parsable \"$@\" $dep \"$dir/slurm/assemble.sbatch\")\n\
                 echo \"${{assemble%%;*}}\"\n",
                tiles = plan.tiles,
                last = plan.passes.len() - 1,
                last_tile = plan.tiles - 1,
            ),
        ),
    ];
    for (name, text) in files {
        let path = slurm.join(name);
        irrgrad::outfile::write_bytes(&path, text.as_bytes())?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::quote;

    #[test]
    fn quoting_keeps_spaces_and_quotes() {
        assert_eq!(quote("/a b/c"), "'/a b/c'");
        assert_eq!(quote("it's"), r"'it'\''s'");
    }
}
