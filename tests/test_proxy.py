"""deploy/: nginx in front of identical dashboard replicas, and the compose file around it.

The static tests check that deploy/nginx.conf is the current rendering of its template,
that it has the websocket settings, and that deploy/compose.yaml's services, ports and
mounted config fit together (no Docker engine runs on these machines). The browser test
runs the real thing with Debian's nginx: two replicas, nginx on a free port under a
private prefix, two browser sessions through it on different replicas, isolated; then one
replica is stopped: the other session goes on working, and the stopped one's page
reconnects through nginx to the survivor with a fresh dashboard.

nginx is required where ``RECS_REQUIRE_BROWSER`` is set (CI: a missing nginx is a
failure); elsewhere the tests that need it skip and say so.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import pwd
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REPO, free_port, open_page, start_server
from test_dashboard import CASES, set_value, table_rows, wait_loaded, wait_update

from app.cli import dashboard_answers

DEPLOY = REPO / "deploy"
V0 = "V0 [km/h]"
W_SIM = "W sim [kWs]"
SESSION_OPENED = re.compile(r"session (\d+) opened")


def _load_render():
    spec = importlib.util.spec_from_file_location("recs_deploy_render", DEPLOY / "render.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


render = _load_render()


@pytest.fixture(scope="module")
def nginx() -> str:
    """The nginx binary (Debian's /usr/sbin/nginx, or RECS_NGINX); fails in CI, else skips."""
    wanted = os.environ.get("RECS_NGINX")
    found = render.find_nginx()
    if found is None:
        reason = f"no nginx at {wanted}" if wanted else \
            "nginx is not installed (apt-get install -y nginx)"
        if os.environ.get("RECS_REQUIRE_BROWSER"):
            pytest.fail(f"RECS_REQUIRE_BROWSER is set but {reason}")
        pytest.skip(reason)
    return found


def _render_args(listen: str, upstreams: list[str], prefix: Path, out: Path) -> list[str]:
    args = [sys.executable, str(DEPLOY / "render.py"), "--listen", listen,
            "--prefix", str(prefix), "--out", str(out)]
    for address in upstreams:
        args += ["--upstream", address]
    if os.geteuid() == 0:  # nginx as root: workers keep our account, so they may use prefix
        args += ["--user", pwd.getpwuid(os.geteuid()).pw_name]
    return args


def _yaml():
    return pytest.importorskip("yaml", reason="PyYAML is in the test extra")


# -- the configuration, statically ------------------------------------------------------


def test_nginx_conf_is_the_rendering_of_its_template():
    assert (DEPLOY / "nginx.conf").read_text() == render.render(
        list(render.COMPOSE_REPLICAS)), \
        "deploy/nginx.conf is stale: run python3 deploy/render.py"


def test_nginx_conf_proxies_websockets_for_long():
    conf = (DEPLOY / "nginx.conf").read_text()
    active = "\n".join(line.split("#", 1)[0] for line in conf.splitlines())
    for directive in ("proxy_http_version 1.1;", "proxy_set_header Upgrade $http_upgrade;",
                      "proxy_set_header Connection $connection_upgrade;",
                      "proxy_read_timeout 3600s;", "proxy_send_timeout 3600s;",
                      "proxy_buffering off;", "least_conn;", "zone recs_replicas 64k;",
                      "location = /healthz",
                      "listen 8080;"):
        assert directive in active, directive
    assert re.search(r"map \$http_upgrade \$connection_upgrade \{\s*default upgrade;", active)
    for sticky in ("ip_hash", "hash ", "sticky"):  # viser's page is stateless: see the conf
        assert sticky not in active, sticky
    assert "statelessly" in conf  # the reason is written down where the choice is made


def test_render_refuses_bad_input():
    for bad in ([], ["no-port"], ["127.0.0.1:80; evil"]):
        with pytest.raises(ValueError):
            render.render(bad)
    with pytest.raises(ValueError):
        render.render(["a:1"], prefix="relative/dir")


def test_compose_runs_the_image_behind_the_rendered_conf():
    compose = _yaml().safe_load((DEPLOY / "compose.yaml").read_text())
    services = compose["services"]
    replicas = sorted(name for name in services if name != "proxy")
    upstreams = re.findall(r"^\s*server (\S+:\d+)", (DEPLOY / "nginx.conf").read_text(), re.M)
    dockerfile = (REPO / "Dockerfile").read_text()
    exposed = re.search(r"^EXPOSE (\d+)$", dockerfile, re.M)[1]
    # every replica is the image on its exposed port, and nginx knows exactly these
    assert len(replicas) >= 2
    assert upstreams == [f"{name}:{exposed}" for name in replicas]
    for name in replicas:
        service = services[name]
        assert service["image"] == "recs-explorer", name  # docker build -t recs-explorer .
        assert service.get("pull_policy") == "never", name
        assert "ports" not in service, f"{name} must be reached through the proxy only"
        assert [str(p) for p in service["expose"]] == [exposed], name
        assert "RECS_MAX_SESSIONS" in service["environment"], name
    proxy = services["proxy"]
    assert proxy["image"].startswith("nginx:")
    listen = re.search(r"^\s*listen (\d+);", (DEPLOY / "nginx.conf").read_text(), re.M)[1]
    assert [str(p) for p in proxy["ports"]] == [f"{listen}:{listen}"]
    (mount,) = proxy["volumes"]
    source, target, mode = mount.split(":")
    assert (DEPLOY / source).resolve() == (DEPLOY / "nginx.conf").resolve()
    assert target == "/etc/nginx/nginx.conf" and mode == "ro"
    assert proxy["depends_on"] == {name: {"condition": "service_healthy"} for name in replicas}
    assert "HEALTHCHECK" in dockerfile  # what service_healthy waits for


def test_rendered_conf_passes_nginx_t(nginx, tmp_path):
    conf = tmp_path / "nginx.conf"
    subprocess.run(_render_args(f"127.0.0.1:{free_port()}", ["127.0.0.1:1", "127.0.0.1:2"],
                                tmp_path, conf), check=True, timeout=30)
    proc = subprocess.run([nginx, "-t", "-p", str(tmp_path), "-c", str(conf)],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "warn" not in proc.stderr, proc.stderr


# -- the real thing ---------------------------------------------------------------------


def _wait(predicate, timeout: float, what: str, interval: float = 0.2):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def _opened(server) -> int:
    return len(SESSION_OPENED.findall(server.log()))


def _w_sim(rows) -> dict[str, float]:
    return {case: float(rows[case][W_SIM]) for case in CASES}


def _rev(page) -> int:
    return page.evaluate("() => Number(document.querySelector('.recs-table').dataset.rev)")


@pytest.mark.browser
@pytest.mark.slow
def test_two_replicas_behind_nginx(nginx, browser, tmp_path):
    replicas, contexts = [], []
    proxy = None
    proxy_log = tmp_path / "nginx.out"

    def evidence() -> str:
        parts = [f"--- replica {i} (port {r.port}):\n{r.log()[-3000:]}"
                 for i, r in enumerate(replicas)]
        for name in ("access.log", "error.log"):
            if (tmp_path / name).exists():
                parts.append(f"--- nginx {name}:\n{(tmp_path / name).read_text()[-3000:]}")
        if proxy_log.exists():
            parts.append(f"--- nginx output:\n{proxy_log.read_text()[-2000:]}")
        return "\n".join(parts)

    try:
        for _ in range(2):
            replicas.append(start_server())
        port = free_port()
        conf = tmp_path / "nginx.conf"
        subprocess.run(_render_args(f"127.0.0.1:{port}", [f"127.0.0.1:{r.port}" for r in replicas],
                                    tmp_path, conf), check=True, timeout=30)
        with open(proxy_log, "w") as out:
            proxy = subprocess.Popen([nginx, "-p", str(tmp_path), "-c", str(conf),
                                      "-g", "daemon off;"], stdout=out, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL)
        url = f"http://127.0.0.1:{port}"
        _wait(lambda: proxy.poll() is not None or not dashboard_answers(f"{url}/healthz"), 20,
              "nginx to answer on /healthz")
        assert proxy.poll() is None, f"nginx exited with {proxy.returncode}\n{evidence()}"

        # Two browser sessions through nginx: both dashboards work, on different replicas.
        holders = []
        pages = []
        for n in (1, 2):
            context, page, record = open_page(browser, url)
            contexts.append(context)
            state = wait_loaded(page)
            assert state["rev"] == 1
            _wait(lambda n=n: sum(_opened(r) for r in replicas) == n, 20,
                  f"session {n} to be opened on a replica")
            (holder,) = [i for i, r in enumerate(replicas) if _opened(r) > holders.count(i)]
            holders.append(holder)
            pages.append((page, record))
        assert holders[0] != holders[1], f"both sessions on replica {holders[0]}\n{evidence()}"
        (page_a, record_a), (page_b, record_b) = pages
        rows_a, rows_b = table_rows(page_a), table_rows(page_b)
        assert list(rows_a) == list(CASES) and rows_a == rows_b  # the defaults on both

        # A's V0 change updates A only (on a different replica, and a session of its own).
        set_value(page_a, V0, 45)
        wait_update(page_a, 1)
        rows_a45 = table_rows(page_a)
        assert all(_w_sim(rows_a45)[c] > _w_sim(rows_a)[c] for c in CASES), rows_a45
        page_b.wait_for_timeout(500)
        assert _rev(page_b) == 1 and table_rows(page_b) == rows_b

        # ... and B's change updates B only.
        set_value(page_b, V0, 25)
        state_b = wait_update(page_b, 1)
        rows_b25 = table_rows(page_b)
        assert all(_w_sim(rows_b25)[c] < _w_sim(rows_b)[c] for c in CASES), rows_b25
        page_a.wait_for_timeout(500)
        assert table_rows(page_a) == rows_a45

        # Stop A's replica (SIGTERM): it stops cleanly, and B's session goes on working.
        stopped = replicas[holders[0]]
        survivor = replicas[holders[1]]
        assert stopped.stop() == 0, evidence()
        assert "recs.serve: stopped" in stopped.log()
        set_value(page_b, V0, 50)
        wait_update(page_b, state_b["rev"])
        rows_b50 = table_rows(page_b)
        assert all(_w_sim(rows_b50)[c] > _w_sim(rows_b25)[c] for c in CASES), rows_b50

        # A's page reconnects through nginx, lands on the survivor in a new session, and
        # hands it the settings it kept (app/restore.py): V0 = 45 again, not the defaults
        _wait(lambda: _opened(survivor) == 2, 30, "A's page to reconnect to the survivor")
        page_a.locator(".recs-status-ok", has_text="V0 = 45 km/h").wait_for(timeout=60_000)
        assert table_rows(page_a) == rows_a45
        assert table_rows(page_b) == rows_b50  # which leaves B's, now on the same replica
        assert not re.search(r"session \d+ closed", survivor.log()), \
            f"B's session was closed\n{evidence()}"

        for record in (record_a, record_b):
            assert record.foreign_urls() == []
            assert record.page_errors == []
        assert all(u.startswith((url, url.replace("http", "ws"), "data:", "blob:"))
                   for u in record_b.urls), record_b.urls  # everything through the proxy
    finally:
        for context in contexts:
            with contextlib.suppress(Exception):  # teardown goes on regardless
                context.close()
        if proxy is not None and proxy.poll() is None:
            proxy.send_signal(signal.SIGQUIT)  # graceful: finish, then exit
            try:
                proxy.wait(10)
            except subprocess.TimeoutExpired:
                proxy.kill()
                proxy.wait()
        statuses = [r.stop() for r in replicas]
    assert statuses == [0, 0], evidence()
    for r in replicas:
        assert "Traceback" not in r.log(), evidence()
