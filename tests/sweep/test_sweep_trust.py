"""A sweep folder and cluster that can be trusted (issue 15, items 4 and 10).

- ``--resume --samples 10`` on a 40-sample folder is refused (exit 2, the folder's record untouched) instead of
  silently rewriting the sweep to 10 samples; ``--resume`` without ``--samples`` keeps 40.
- The local Dask cluster of ``murkit sweep`` speaks TLS with credentials made for the run: another local
  process with a client without them, or with credentials of its own, is refused by the real scheduler (so
  it cannot ``client.run`` code in the workers), while the sweep's own client runs tasks; its HTTP server
  serves no dashboard or JSON pages.
"""

from __future__ import annotations

import json
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from sweep_cases import SEED, murkit, surge_doc, write_doc

from murkit.errors import MurkitInputError
from murkit.sweep import plan_from_dict, resume_folder, start_folder

#: Connection attempts of the refused clients (s); far above a local TLS handshake.
CONNECT_TIMEOUT = "10s"
#: Hang guard of the intruder process, s.
INTRUDER_TIMEOUT_S = 180.0

#: A local process that tries to use the sweep's scheduler: prints "refused" or what it managed to run.
INTRUDER = """\
import sys
from distributed import Client
from distributed.security import Security

kwargs = {"security": Security.temporary()} if sys.argv[2] == "own-ca" else {}
try:
    client = Client(sys.argv[1], timeout=sys.argv[3], **kwargs)
except Exception as err:
    print("refused", type(err).__name__)
    sys.exit(0)
print("connected; ran", client.run(lambda: 42))
sys.exit(1)
"""


def test_resume_with_fewer_samples_is_refused_and_the_record_kept(tmp_path: Path) -> None:
    """A folder started for 40 samples: ``--resume --samples 10`` exits 2 naming 40 and ``--samples``, no
    cluster is started and sweep.json still says 40; resuming without ``--samples`` continues to 40."""
    plan = plan_from_dict(surge_doc(), file="surge.yaml")
    out = tmp_path / "out"
    start_folder(out, plan, 40)
    scenario = write_doc(tmp_path / "surge.yaml", surge_doc(seed=SEED))
    proc = murkit("sweep", str(scenario), "--resume", "--samples", "10", "--out", "out", cwd=tmp_path)
    assert proc.returncode == 2 and "40" in proc.stderr and "--samples" in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr
    assert json.loads((out / "sweep.json").read_text())["samples"] == 40
    with pytest.raises(MurkitInputError, match="40 samples"):
        resume_folder(out, plan, 10)
    assert resume_folder(out, plan, None)[1] == 40
    assert resume_folder(out, plan, 50)[1] == 50  # more samples extend the sweep


def _http_status(url: str) -> int | None:
    """HTTP status of a GET, or None when nothing answers."""
    try:
        with urllib.request.urlopen(url, timeout=10) as response:
            return int(response.status)
    except urllib.error.HTTPError as err:
        return int(err.code)
    except (urllib.error.URLError, OSError):
        return None


def test_local_cluster_refuses_clients_without_its_credentials() -> None:
    """The sweep's local cluster: the scheduler address is ``tls://127.0.0.1``; an intruder process with no
    credentials and one with credentials of its own (another certificate authority) are both refused; the
    sweep's client runs a task; no dashboard page, JSON or Prometheus route is served."""
    pytest.importorskip("distributed.security")
    from murkit.sweep.runner import sweep_client

    with sweep_client(workers=1) as (client, where):
        address = client.scheduler.address
        assert address.startswith("tls://127.0.0.1:"), address
        assert client.submit(pow, 2, 10).result() == 1024
        for credentials in ("none", "own-ca"):
            intruder = subprocess.run(
                [sys.executable, "-c", INTRUDER, address, credentials, CONNECT_TIMEOUT],
                capture_output=True,
                text=True,
                timeout=INTRUDER_TIMEOUT_S,
            )
            assert intruder.returncode == 0 and intruder.stdout.startswith("refused"), (
                credentials,
                intruder.stdout,
                intruder.stderr[-2000:],
            )
        port = client.scheduler_info()["services"].get("dashboard")
        if port is not None:
            for page in ("status", "info/main/workers.html", "json/identity.json", "metrics"):
                assert _http_status(f"http://127.0.0.1:{port}/{page}") in (None, 404), page
        assert "dashboard" not in where
