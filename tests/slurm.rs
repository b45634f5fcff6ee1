//! A real single-node Slurm cluster runs a study's job array and merge job (DESIGN.md §9).
//!
//! The test starts munged (a fresh 1024-byte key, its own socket) and slurmctld and slurmd
//! with a configuration in its temporary folder (SlurmUser=root, proctrack/linuxproc,
//! task/none, select/cons_tres, one node named after this machine with its cores, free
//! ports), submits the scripts `mvis study slurm` writes with `sbatch` (the merge with
//! `--dependency=afterok:<array job>`), waits for the merge with a bounded timeout, checks
//! that the merged study.csv is byte-identical to a local run, and stops the daemons it
//! started by the pids in their pid files. Slurm's packages come from `.ci/run` (or are
//! installed here): a missing component fails the test, nothing is skipped.

#![allow(clippy::unwrap_used, missing_docs)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use mvis_test_support::{repo_path, require_program, run_mvis, stderr};

const EXE: &str = env!("CARGO_BIN_EXE_mvis");

/// The daemons this test started, stopped (by pid) when it ends, pass or fail.
struct Cluster {
    dir: PathBuf,
    pid_files: Vec<PathBuf>,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        for p in self.pid_files.iter().rev() {
            if let Some(pid) = std::fs::read_to_string(p)
                .ok()
                .and_then(|t| t.trim().parse::<i32>().ok())
            {
                let _ = Command::new("kill").arg(pid.to_string()).status();
                // Wait (bounded) for it to go.
                let start = Instant::now();
                while Path::new(&format!("/proc/{pid}")).exists()
                    && start.elapsed() < Duration::from_secs(10)
                {
                    // A zombie of ours has no cmdline left; it is gone for Slurm's purposes.
                    let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
                    if cmdline.is_empty() {
                        break;
                    }
                    std::thread::sleep(Duration::from_millis(100));
                }
            }
        }
        let _ = &self.dir;
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn output(cmd: &mut Command) -> String {
    let o = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    assert!(
        o.status.success(),
        "{cmd:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn start_cluster(dir: &Path) -> (Cluster, PathBuf) {
    let lock_dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    for bin in ["munged", "slurmctld", "slurmd", "sbatch", "sinfo"] {
        require_program(bin, &["slurm-wlm"], &lock_dir);
    }
    for sub in ["munge", "spool", "state", "log"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o700)).unwrap();
    std::fs::set_permissions(dir.join("munge"), std::fs::Permissions::from_mode(0o700)).unwrap();
    // A fresh munge key: 1024 random bytes, mode 0400.
    let key = dir.join("munge/munge.key");
    let mut bytes = vec![0u8; 1024];
    std::fs::File::open("/dev/urandom")
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut bytes))
        .unwrap();
    std::fs::write(&key, &bytes).unwrap();
    std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o400)).unwrap();
    let socket = dir.join("munge/munge.sock");
    let mut cluster = Cluster {
        dir: dir.to_path_buf(),
        pid_files: Vec::new(),
    };
    let munge_pid = dir.join("munge/munged.pid");
    output(
        Command::new("munged")
            .arg("--force")
            .arg(format!("--socket={}", socket.display()))
            .arg(format!("--key-file={}", key.display()))
            .arg(format!(
                "--log-file={}",
                dir.join("log/munged.log").display()
            ))
            .arg(format!("--pid-file={}", munge_pid.display()))
            .arg(format!("--seed-file={}", dir.join("munge/seed").display())),
    );
    cluster.pid_files.push(munge_pid);
    let host = output(Command::new("hostname").arg("-s"))
        .trim()
        .to_string();
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let d = |p: &str| dir.join(p).display().to_string();
    let conf = format!(
        "ClusterName=mvis\nSlurmctldHost={host}\nAuthType=auth/munge\nAuthInfo=socket={socket}\nCredType=cred/munge\n\
         ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\nSelectType=select/cons_tres\n\
         SelectTypeParameters=CR_Core\nSchedulerType=sched/backfill\nReturnToService=2\n\
         SlurmUser=root\nSlurmdUser=root\nMpiDefault=none\nJobAcctGatherType=jobacct_gather/none\n\
         AccountingStorageType=accounting_storage/none\nSlurmctldPort={p1}\nSlurmdPort={p2}\n\
         SlurmctldPidFile={ctld_pid}\nSlurmdPidFile={d_pid}\nSlurmdSpoolDir={spool}\n\
         StateSaveLocation={state}\nSlurmctldLogFile={ctld_log}\nSlurmdLogFile={d_log}\n\
         NodeName={host} CPUs={cpus} RealMemory=2000 State=UNKNOWN\n\
         PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP\n",
        socket = socket.display(),
        p1 = free_port(),
        p2 = free_port(),
        ctld_pid = d("slurmctld.pid"),
        d_pid = d("slurmd.pid"),
        spool = d("spool"),
        state = d("state"),
        ctld_log = d("log/slurmctld.log"),
        d_log = d("log/slurmd.log"),
    );
    let conf_path = dir.join("slurm.conf");
    std::fs::write(&conf_path, conf).unwrap();
    for (daemon, pid) in [("slurmctld", "slurmctld.pid"), ("slurmd", "slurmd.pid")] {
        output(Command::new(daemon).env("SLURM_CONF", &conf_path));
        cluster.pid_files.push(dir.join(pid));
        std::thread::sleep(Duration::from_millis(500));
    }
    // The node comes up idle within seconds.
    let start = Instant::now();
    loop {
        let s = output(
            Command::new("sinfo")
                .env("SLURM_CONF", &conf_path)
                .args(["-h", "-o", "%t"]),
        );
        if s.trim() == "idle" {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "the node is not idle after 60 s (sinfo: {s:?}); slurmctld log:\n{}",
            std::fs::read_to_string(dir.join("log/slurmctld.log")).unwrap_or_default()
        );
        std::thread::sleep(Duration::from_millis(300));
    }
    (cluster, conf_path)
}

#[test]
fn a_slurm_job_array_and_its_merge_job_reproduce_the_local_study() {
    let tmp = tempfile::tempdir().unwrap();
    let (cluster, conf) = start_cluster(&tmp.path().join("cluster"));
    let study = repo_path("studies/tolerance_monte_carlo.toml");
    // The local run.
    let local = tmp.path().join("local");
    let o = run_mvis(
        EXE,
        &[
            "study",
            study.to_str().unwrap(),
            "--out",
            local.to_str().unwrap(),
            "-q",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // The scripts, submitted as their hint says: the array, then the merge after it.
    let out = tmp.path().join("cluster_run");
    let o = run_mvis(
        EXE,
        &[
            "study",
            "slurm",
            study.to_str().unwrap(),
            "--shards",
            "4",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let submit = std::fs::read_to_string(out.join("submit.sbatch")).unwrap();
    assert!(
        submit.contains("#SBATCH --array=0-3")
            && submit.contains("--shard \"${SLURM_ARRAY_TASK_ID}/4\""),
        "{submit}"
    );
    let sbatch = |args: &[&str]| {
        output(
            Command::new("sbatch")
                .env("SLURM_CONF", &conf)
                .arg("--parsable")
                .args(args),
        )
        .trim()
        .split(';')
        .next()
        .unwrap()
        .to_string()
    };
    let array = sbatch(&[out.join("submit.sbatch").to_str().unwrap()]);
    let merge = sbatch(&[
        &format!("--dependency=afterok:{array}"),
        out.join("merge.sbatch").to_str().unwrap(),
    ]);
    // Wait (bounded) for the merge job to leave the queue.
    let start = Instant::now();
    loop {
        let q = output(
            Command::new("squeue")
                .env("SLURM_CONF", &conf)
                .args(["-h", "-o", "%i %T"]),
        );
        if q.trim().is_empty() {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "jobs still queued after 300 s:\n{q}\nslurmctld log:\n{}",
            std::fs::read_to_string(cluster.dir.join("log/slurmctld.log")).unwrap_or_default()
        );
        std::thread::sleep(Duration::from_millis(500));
    }
    let merged = out.join("study.csv");
    assert!(
        merged.exists(),
        "the merge job {merge} wrote no study.csv; its log:\n{}\ntask logs: {:?}",
        std::fs::read_to_string(out.join(format!("slurm-merge-{merge}.out"))).unwrap_or_default(),
        std::fs::read_dir(&out)
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect::<Vec<_>>()
    );
    for i in 0..4 {
        assert!(out.join(format!("shard-{i}-of-4.csv")).exists());
        assert!(
            out.join(format!("slurm-{array}_{i}.out")).exists(),
            "task {i} left no log"
        );
    }
    assert_eq!(
        std::fs::read(&merged).unwrap(),
        std::fs::read(local.join("study.csv")).unwrap(),
        "the cluster's merged study.csv differs from the local run"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("study.json")).unwrap()).unwrap();
    assert_eq!(
        summary["counts"]["ok"].as_u64().unwrap() + summary["counts"]["failed"].as_u64().unwrap(),
        500
    );
    drop(cluster);
}
