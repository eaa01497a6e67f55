"""The container, checked without a container engine: the Dockerfile and compose file parse and keep
their promises (multi-stage, non-root, health check, editor never published, credentials from an env
file, named data volume); the Caddyfile passes Caddy's own validator and, run for real on 127.0.0.1 in
front of a real `colmas serve`, refuses requests without the right password; and the commands the
image runs work from a clean virtual environment holding only what the build stage copies.

Needs the `caddy` binary (Debian package; `scripts/test.sh` installs it) and PyYAML (test extra)."""

from __future__ import annotations

import base64
import os
import shlex
import shutil
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
DOCKER = ROOT / "docker"
USER, PASSWORD = "planner", "correct horse battery staple"


def instructions(path: Path) -> list[tuple[str, str]]:
    """(INSTRUCTION, arguments) of a Dockerfile, continuation lines joined, comments dropped."""
    out: list[tuple[str, str]] = []
    pending = ""
    for raw in path.read_text().splitlines():
        line = raw.strip()
        if not pending and (not line or line.startswith("#")):
            continue
        if line.endswith("\\"):
            pending += line[:-1] + " "
            continue
        word, _, rest = (pending + line).partition(" ")
        out.append((word.upper(), rest.strip()))
        pending = ""
    return out


def stages(path: Path) -> list[list[tuple[str, str]]]:
    result: list[list[tuple[str, str]]] = []
    for ins in instructions(path):
        if ins[0] == "FROM":
            result.append([])
        assert result, "a Dockerfile starts with FROM"
        result[-1].append(ins)
    return result


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def caddy() -> str:
    found = shutil.which("caddy")
    assert found, "the caddy binary is missing: scripts/test.sh installs it (apt-get install caddy)"
    return found


def status(url: str, auth: tuple[str, str] | None = None) -> int:
    request = urllib.request.Request(url)
    if auth:
        request.add_header("Authorization", "Basic " + base64.b64encode(":".join(auth).encode()).decode())
    try:
        with urllib.request.urlopen(request, timeout=60) as response:  # patient: the CPU is shared
            return int(response.status)
    except urllib.error.HTTPError as exc:
        return int(exc.code)


def wait_until_up(url: str, proc: subprocess.Popen[bytes], timeout_s: float = 90.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"{proc.args} exited with {proc.returncode}"
        try:
            status(url)
            return
        except (urllib.error.URLError, OSError):
            time.sleep(0.3)
    raise AssertionError(f"{url} did not answer within {timeout_s} s")


def stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def test_dockerfile_is_multi_stage_non_root_with_a_health_check() -> None:
    build, final = stages(DOCKER / "Dockerfile")  # exactly two stages
    assert build[0][1].endswith("AS build")
    assert any(i == "RUN" and "pip wheel" in a for i, a in build)
    copies = [a for i, a in final if i == "COPY"]
    assert any(a.startswith("--from=build /wheels") for a in copies)
    assert not any(i == "RUN" and ("gcc" in a or "build-essential" in a) for i, a in final)
    users = [a for i, a in final if i == "USER"]
    assert users and users[-1] not in ("root", "0")
    health = [a for i, a in final if i == "HEALTHCHECK"]
    assert len(health) == 1 and "CMD [" in health[0] and "/usr/local/bin/colmas-healthcheck" in health[0]
    cmd = [a for i, a in final if i == "CMD"]
    assert cmd == ['["colmas", "serve", "--host", "0.0.0.0", "--port", "8080"]']
    for stage in (build, final):  # every file the image copies from the repository exists
        for ins, args in stage:
            if ins == "COPY" and "--from=" not in args:
                sources = [w for w in shlex.split(args) if not w.startswith("--")][:-1]
                assert all((ROOT / s).exists() for s in sources), args
    text = (DOCKER / "Dockerfile").read_text().lower()
    assert "password" not in text and "colmas_user" not in text  # no credentials baked in


def test_compose_puts_the_editor_behind_the_proxy_only() -> None:
    doc = yaml.safe_load((DOCKER / "compose.yaml").read_text())
    services = doc["services"]
    assert set(services) == {"colmas", "proxy"}
    editor, proxy = services["colmas"], services["proxy"]
    assert "ports" not in editor and editor["expose"] == ["8080"]  # never published to the host
    assert editor["networks"] == ["internal"] and doc["networks"]["internal"]["internal"] is True
    assert "colmas-data:/data" in editor["volumes"] and "colmas-data" in doc["volumes"]
    assert editor["build"]["dockerfile"] == "docker/Dockerfile"
    assert proxy["env_file"] == ["colmas.env"]
    assert proxy["ports"] == ["${COLMAS_BIND:-127.0.0.1}:8080:8080"]  # loopback unless the user says otherwise
    assert "./Caddyfile:/etc/caddy/Caddyfile:ro" in proxy["volumes"]
    assert proxy["depends_on"]["colmas"]["condition"] == "service_healthy"
    assert "COLMAS_PASSWORD_HASH" not in str(proxy.get("environment", {}))  # credentials only from the env file
    example = (DOCKER / "colmas.env.example").read_text()
    assert "COLMAS_PASSWORD_HASH=\n" in example  # the example carries no password
    assert "docker/colmas.env" in (ROOT / ".gitignore").read_text().splitlines()


def test_caddy_validates_the_caddyfile() -> None:
    hashed = subprocess.run([caddy(), "hash-password", "--plaintext", PASSWORD], capture_output=True, text=True,
                            check=True, timeout=60).stdout.strip()
    env = {**os.environ, "COLMAS_USER": USER, "COLMAS_PASSWORD_HASH": hashed}
    done = subprocess.run([caddy(), "validate", "--config", str(DOCKER / "Caddyfile"), "--adapter", "caddyfile"],
                          env=env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and "Valid configuration" in done.stdout + done.stderr, done.stderr
    env.pop("COLMAS_PASSWORD_HASH")  # a user without a password hash is refused at start-up
    broken = subprocess.run([caddy(), "validate", "--config", str(DOCKER / "Caddyfile"), "--adapter", "caddyfile"],
                            env=env, capture_output=True, text=True, timeout=60)
    assert broken.returncode != 0 and "cannot be empty" in broken.stderr


@pytest.fixture(scope="module")
def venv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A clean virtual environment with colmas installed from the files the build stage copies."""
    root = tmp_path_factory.mktemp("image")
    src = root / "src"
    src.mkdir()
    build = stages(DOCKER / "Dockerfile")[0]
    for ins, args in build:
        if ins == "COPY":
            *sources, _ = shlex.split(args)
            for s in sources:
                (shutil.copytree if (ROOT / s).is_dir() else shutil.copy2)(ROOT / s, src / Path(s).name)
    # system site packages: the dependencies are there already (the image gets them as wheels)
    subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", str(root / "venv")], check=True,
                   timeout=120)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    subprocess.run([str(root / "venv" / "bin" / "pip"), "install", "-q", "--no-deps", "--no-build-isolation",
                    "--no-index", str(src)], check=True, env=env, timeout=300)
    return root / "venv"


def clean_env(**extra: str) -> dict[str, str]:
    return {**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"}, **extra}


def test_the_image_commands_run_in_a_clean_venv(venv: Path, tmp_path: Path) -> None:
    where = subprocess.run([str(venv / "bin" / "python"), "-c", "import colmas_app; print(colmas_app.__file__)"],
                           capture_output=True, text=True, env=clean_env(), cwd=tmp_path, check=True)
    assert where.stdout.strip().startswith(str(venv))  # this copy, not the developer's checkout
    for args in (["serve", "--help"], ["sweep", "--help"], ["run", "--help"]):
        done = subprocess.run([str(venv / "bin" / "colmas"), *args], capture_output=True, text=True,
                              env=clean_env(), cwd=tmp_path, timeout=120)
        assert done.returncode == 0 and "usage: colmas" in done.stdout, done.stderr
    maps = subprocess.run([str(venv / "bin" / "python"), "-c", "from colmas_app.graphs.maps import classic_maps; "
                           "print(classic_maps()['map_a'])"], capture_output=True, text=True, env=clean_env(),
                          cwd=tmp_path, check=True)
    assert maps.stdout.strip().startswith(str(venv))  # the classic maps ship inside the installed package


@pytest.fixture
def served(venv: Path, tmp_path: Path) -> Iterator[str]:
    """`colmas serve` from the venv, the image's command with 127.0.0.1 for 0.0.0.0, in an empty folder."""
    port = free_port()
    proc = subprocess.Popen([str(venv / "bin" / "colmas"), "serve", "--host", "127.0.0.1", "--port", str(port)],
                            env=clean_env(), cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}/"
    try:
        wait_until_up(url, proc)
        yield url
    finally:
        stop(proc)


def test_health_check_and_the_proxy_in_front_of_the_editor(served: str, venv: Path, tmp_path: Path) -> None:
    health = [str(venv / "bin" / "python"), str(DOCKER / "healthcheck.py")]
    assert subprocess.run(health, env=clean_env(COLMAS_HEALTH_URL=served), timeout=30).returncode == 0
    down = f"http://127.0.0.1:{free_port()}/"
    assert subprocess.run(health, env=clean_env(COLMAS_HEALTH_URL=down), timeout=30).returncode == 1

    hashed = subprocess.run([caddy(), "hash-password", "--plaintext", PASSWORD], capture_output=True, text=True,
                            check=True, timeout=60).stdout.strip()
    port = free_port()
    env = clean_env(COLMAS_USER=USER, COLMAS_PASSWORD_HASH=hashed, COLMAS_SITE=f"http://127.0.0.1:{port}",
                    COLMAS_UPSTREAM=served.removeprefix("http://").rstrip("/"),
                    HOME=str(tmp_path), XDG_DATA_HOME=str(tmp_path), XDG_CONFIG_HOME=str(tmp_path))
    proxy = subprocess.Popen([caddy(), "run", "--config", str(DOCKER / "Caddyfile"), "--adapter", "caddyfile"],
                             env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}/"
    try:
        wait_until_up(url, proxy, timeout_s=30)
        assert status(url) == 401
        assert status(url, (USER, "wrong")) == 401
        assert status(url, ("someone", PASSWORD)) == 401
        assert status(url, (USER, PASSWORD)) == 200
        assert status(served) == 200  # the same page, straight from the editor
    finally:
        stop(proxy)
