"""The package as users deploy it on Dask: ``pip install ./scripts`` into a fresh directory, a
``dask scheduler`` and ``dask worker`` processes started separately (subprocesses on localhost,
working directory outside the repository, so only the installed package is importable there), and
the FMU shipped with the tasks. The scheduler needs the package too (Dask's scheduler unpickles
the task graph); a scheduler or a worker without it is a clear error, not a traceback.

The scheduler and worker processes run a bare interpreter (:func:`bare_python`): this
environment's packages (dask, numpy, fmpy, ...) but not the editable install of the package that
``./scripts/setup-python`` puts into .venv, so what they import is what a machine without the
package, or with only ``pip install ./scripts``, has."""
import os
import shutil
import subprocess
import sys
import sysconfig
import time

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCRIPTS = os.path.join(ROOT, "scripts")
sys.path.insert(0, SCRIPTS)

from gearpair.driver import HEAVY, LIGHT  # noqa: E402
from gearpair.maps import two_parameter_map  # noqa: E402
from gearpair.parallel import WorkerSetupError, worker_info  # noqa: E402
from gearpair.sweep import sweep  # noqa: E402


def _clean_env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "GEARPAIR_FMU")}
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def bare_python(tmp_path_factory):
    """A virtual environment of this interpreter without pip that sees this environment's
    site-packages through a .pth file. The .pth files *in* those site-packages (the editable
    install of gearpair and drivetrain among them) are not processed from there, so the package is
    not importable: only the third-party packages are."""
    venv = tmp_path_factory.mktemp("bare") / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True,
                   timeout=120)
    python = venv / "bin" / "python"
    purelib = subprocess.run([str(python), "-c", "import sysconfig; "
                              "print(sysconfig.get_paths()['purelib'])"], check=True,
                             capture_output=True, text=True).stdout.strip()
    paths = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    with open(os.path.join(purelib, "this-environment.pth"), "w") as f:
        f.write("\n".join(sorted(paths)) + "\n")
    probe = subprocess.run([str(python), "-c", "import dask, numpy, fmpy; import gearpair"],
                           env=_clean_env(), cwd=venv, capture_output=True, text=True)
    assert "No module named 'gearpair'" in probe.stderr, probe.stderr
    return str(python)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """``pip install ./scripts`` (a copy, so the source tree gets no build directory) into a
    target directory; no index: setuptools comes from the test environment."""
    base = tmp_path_factory.mktemp("install")
    src = base / "src"
    shutil.copytree(SCRIPTS, src, ignore=shutil.ignore_patterns(
        "__pycache__", "build", "*.egg-info", "bench", "*.txt", "build-fmu", "reproduce", "test",
        "setup-python"))
    target = base / "site"
    p = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                        "--no-build-isolation", "--no-index", "--target", str(target), str(src)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr
    assert (target / "gearpair" / "maps.py").is_file() and (target / "bin" / "gearpair").is_file()
    return target


class Processes:
    """Subprocesses started by this test (stopped by their own process ids only)."""

    def __init__(self):
        self.procs = []

    def start(self, args, env, cwd, log):
        f = open(log, "w")
        p = subprocess.Popen(args, env=env, cwd=cwd, stdout=f, stderr=subprocess.STDOUT,
                             start_new_session=True)
        p._log = f
        self.procs.append(p)
        return p

    def stop(self, p):
        if p.poll() is None:
            p.terminate()
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, 9)              # the group this test started for p
                p.wait(timeout=10)
        p._log.close()

    def stop_all(self):
        for p in reversed(self.procs):
            self.stop(p)


def start_scheduler(procs, work, env, python):
    sched_file = work / "scheduler.json"
    procs.start([python, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                 "--no-dashboard", "--scheduler-file", str(sched_file)], env, work,
                work / "scheduler.log")
    for _ in range(300):
        if sched_file.exists() and sched_file.stat().st_size:
            break
        time.sleep(0.1)
    else:
        pytest.fail("dask scheduler did not start: " + (work / "scheduler.log").read_text())
    return sched_file


def test_scheduler_without_the_package_is_a_clear_error(tmp_path, fmu_path, bare_python):
    from distributed import Client

    procs = Processes()
    try:
        sched_file = start_scheduler(procs, tmp_path, _clean_env(), bare_python)
        with Client(scheduler_file=str(sched_file), timeout="30s") as client:
            with pytest.raises(WorkerSetupError) as e:
                sweep(str(fmu_path), HEAVY, "xi", [0.1], transient=10, keep=16,
                      scheduler=client, progress=False)
        assert "scheduler" in str(e.value) and "No module named 'gearpair'" in str(e.value)
    finally:
        procs.stop_all()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory, site, bare_python):
    """A separately started ``dask scheduler`` with the installed package (no workers yet)."""
    from distributed import Client

    work = tmp_path_factory.mktemp("dask")
    procs = Processes()
    sched_file = start_scheduler(procs, work, _clean_env(PYTHONPATH=str(site)), bare_python)
    client = Client(scheduler_file=str(sched_file), timeout="30s")
    yield {"address": client.scheduler.address, "client": client, "procs": procs, "dir": work,
           "python": bare_python}
    client.close()
    procs.stop_all()


def start_workers(cluster, n, env, name):
    p = cluster["procs"].start([cluster["python"], "-m", "dask", "worker", cluster["address"],
                                "--nworkers", str(n), "--nthreads", "1", "--no-dashboard",
                                "--name", name, "--local-directory", str(cluster["dir"])],
                               env, cluster["dir"], cluster["dir"] / f"{name}.log")
    cluster["client"].wait_for_workers(n, timeout=60)
    return p


def wait_no_workers(client, timeout=30):
    end = time.time() + timeout
    while client.scheduler_info()["workers"] and time.time() < end:
        time.sleep(0.2)
    assert not client.scheduler_info()["workers"]


def test_worker_without_the_package_is_a_clear_error(cluster, fmu_path):
    p = start_workers(cluster, 1, _clean_env(), "bare")
    try:
        with pytest.raises(WorkerSetupError) as e:
            sweep(str(fmu_path), HEAVY, "xi", [0.1, 0.2], transient=10, keep=16,
                  scheduler=cluster["address"], progress=False)
        assert "No module named 'gearpair'" in str(e.value)
        assert "pip install ./scripts" in str(e.value)
    finally:
        cluster["procs"].stop(p)
        wait_no_workers(cluster["client"])


@pytest.fixture(scope="module")
def workers(cluster, site):
    """Two worker processes that have the installed package (and nothing of the repository)."""
    p = start_workers(cluster, 2, _clean_env(PYTHONPATH=str(site)), "installed")
    yield cluster
    cluster["procs"].stop(p)


def test_map_on_separate_workers_equals_local(workers, site, fmu_path, tmp_path):
    # the FMU from a path only the client knows about: the workers get its bytes
    fmu = tmp_path / "client-only" / "GearPair.fmu"
    fmu.parent.mkdir()
    shutil.copy(fmu_path, fmu)
    kw = dict(transient=300, keep=64, progress=False)
    xs, ys = [0.03, 0.12], [0.8, 1.0, 1.3]
    remote = two_parameter_map(str(fmu), LIGHT, "xi", xs, "omega", ys,
                               scheduler=workers["address"], **kw)
    local = two_parameter_map(str(fmu), LIGHT, "xi", xs, "omega", ys, workers=1, **kw)
    assert remote["meta"]["scheduler"] == workers["address"]
    assert [(r["class"], r["lyapunov"], r["last_point"]) for r in remote["records"]] == \
        [(r["class"], r["lyapunov"], r["last_point"]) for r in local["records"]]
    info = workers["client"].run(worker_info)
    assert len(info) == 2
    for v in info.values():
        assert v["module"] == str(site / "gearpair")     # the installed copy
    extracted = [u for v in info.values() for u in v["fmus"].values()]
    assert extracted and all(os.path.isdir(u) for u in extracted)
    assert len({d for v in info.values() for d in v["fmus"]}) == 1   # one FMU, one digest


def test_sweeps_and_continuation_on_separate_workers(workers, fmu_path):
    xis = [0.03, 0.08, 0.12, 0.18]
    kw = dict(transient=300, keep=64, progress=False)
    local = sweep(str(fmu_path), LIGHT, "xi", xis, workers=1, **kw)["records"]
    remote = sweep(str(fmu_path), LIGHT, "xi", xis, scheduler=workers["address"],
                   chunks_per_worker=2, **kw)["records"]
    assert [r["poincare"] for r in remote] == [r["poincare"] for r in local]
    res = sweep(str(fmu_path), HEAVY, "xi", [0.1, 0.15, 0.2], mode="updown", transient=500,
                keep=32, transient_cont=100, scheduler=workers["client"], progress=False)
    modes = [r["mode"] for r in res["records"]]
    assert modes.count("up") == 3 and modes.count("down") == 3
    assert all(r["class"] == "P1" for r in res["records"])


def test_response_and_basins_on_separate_workers(workers, fmu_path):
    from gearpair.basins import basins
    from gearpair.response import frequency_response

    kw = dict(transient=300, transient_cont=50, keep=16, samples_per_period=50, progress=False)
    p = dict(HEAVY, xi=0.032)
    remote = frequency_response(str(fmu_path), p, [0.9, 1.0], scheduler=workers["address"], **kw)
    local = frequency_response(str(fmu_path), p, [0.9, 1.0], workers=1, **kw)
    assert [(r["mode"], r["x_pp"], r["end_state"]) for r in remote["records"]] == \
        [(r["mode"], r["x_pp"], r["end_state"]) for r in local["records"]]
    b = basins(str(fmu_path), p, nx=2, max_periods=400, scheduler=workers["address"],
               progress=False)
    assert len(b["records"]) == 4 and b["attractors"]


def test_installed_console_command_runs_a_map_on_the_cluster(workers, site, fmu_path, tmp_path):
    exe = [workers["python"], str(site / "bin" / "gearpair")]   # the script, bare interpreter
    env = _clean_env(PYTHONPATH=str(site))
    h = subprocess.run([*exe, "map", "--help"], env=env, cwd=tmp_path, capture_output=True,
                       text=True, timeout=60)
    assert h.returncode == 0 and "usage: gearpair map" in h.stdout and "(default: 200)" in h.stdout
    out = tmp_path / "m"
    p = subprocess.run([*exe, "map", "--fmu", str(fmu_path), "--load", "heavy", "--x", "xi",
                        "--y", "Fh", "--nx", "3", "--ny", "2", "--transient", "200", "--keep",
                        "32", "--scheduler", workers["address"], "--no-progress", "-o",
                        str(out)], env=env, cwd=tmp_path, capture_output=True, text=True,
                       timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr
    for ext in (".json", ".csv", ".png"):
        assert (tmp_path / f"m{ext}").is_file()
    assert "6 points" in p.stdout
