"""`--executor dask-local` is a private cluster: TLS with credentials made for the run, no
unauthenticated client gets in, no HTTP dashboard; an external cluster is reached over TLS
with Dask's own configuration (issue 14, item 14)."""

import socket
import subprocess
import sys
import urllib.error
import urllib.request

import pytest

distributed = pytest.importorskip("distributed")
pytest.importorskip("cryptography")

from archie_sim.sweep.executors.dask import (  # noqa: E402 - after the importorskip above
    DaskExecutor,
    DaskExecutorError,
    start_private_cluster,
)

DASHBOARD_PORT = 8787  # Dask's default dashboard port


def _listening(port: int) -> bool:
    with socket.socket() as probe:
        probe.settimeout(1.0)
        return probe.connect_ex(("127.0.0.1", port)) == 0


def _add(x):
    return x + 1


@pytest.fixture(scope="module")
def private():
    taken = _listening(DASHBOARD_PORT)  # by another program before the cluster starts
    cluster, security = start_private_cluster(1)
    try:
        yield cluster, security, taken
    finally:
        cluster.close()


def test_the_local_cluster_speaks_tls_with_its_own_credentials(private):
    cluster, security, _ = private
    assert cluster.scheduler_address.startswith("tls://127.0.0.1:")
    with distributed.Client(cluster.scheduler_address, security=security, timeout=30) as client:
        assert client.submit(_add, 1).result(timeout=60) == 2
        assert all(address.startswith("tls://") for address in client.scheduler_info()["workers"])


CONNECT = """
import sys
import distributed
address, how = sys.argv[1:]
security = distributed.Security.temporary() if how == "other" else None
try:
    distributed.Client(address, security=security, timeout=5).close()
except Exception as exc:
    print("refused", type(exc).__name__)
else:
    print("connected")
"""


@pytest.mark.parametrize("how", ["plain tcp", "tls, no credentials", "tls, other credentials"])
def test_a_client_without_the_run_s_credentials_cannot_connect(private, how):
    """Each attempt in a fresh process (a refused client may leave threads behind)."""
    cluster, _, _ = private
    address = cluster.scheduler_address
    if how == "plain tcp":
        address = address.replace("tls://", "tcp://")
    kind = "other" if how == "tls, other credentials" else "none"  # other: a valid identity, not the run's
    attempt = subprocess.run(
        [sys.executable, "-c", CONNECT, address, kind], capture_output=True, text=True, check=False, timeout=300
    )
    assert attempt.stdout.startswith("refused"), (attempt.stdout, attempt.stderr[-2000:])


def test_no_http_dashboard(private):
    cluster, _, taken = private
    server = cluster.scheduler.http_server  # the scheduler's HTTP server: loopback, random port, no pages
    addresses = [sock.getsockname()[:2] for sock in server._sockets.values()]
    assert addresses and all(host == "127.0.0.1" and port != DASHBOARD_PORT for host, port in addresses)
    if not taken:
        assert not _listening(DASHBOARD_PORT)
    for _, port in addresses:
        for page in ("/status", "/info/main/workers.html", "/health", "/metrics", "/json/identity.json"):
            with pytest.raises(urllib.error.HTTPError) as answer:
                urllib.request.urlopen(f"http://127.0.0.1:{port}{page}", timeout=5)
            assert answer.value.code == 404


def test_an_external_tls_cluster_with_dask_s_configuration(tmp_path):
    """`--executor dask --scheduler tls://...` takes its credentials from Dask's configuration
    (here set in process; the DASK_DISTRIBUTED__COMM__TLS__* variables do the same)."""
    import dask

    cluster, security = start_private_cluster(1)
    try:
        files = {}
        for name, pem in [
            ("ca", security.tls_ca_file),
            ("cert", security.tls_client_cert),
            ("key", security.tls_client_key),
        ]:
            files[name] = tmp_path / f"{name}.pem"
            files[name].write_text(pem)
        config = {
            "distributed.comm.tls.ca-file": str(files["ca"]),
            "distributed.comm.tls.client.cert": str(files["cert"]),
            "distributed.comm.tls.client.key": str(files["key"]),
            "distributed.comm.require-encryption": True,
        }
        with dask.config.set(config):
            executor = DaskExecutor(scheduler=cluster.scheduler_address, connect_timeout=20)
            (done,) = list(executor.map_unordered(_add, [41]))
        assert done.ok and done.value == 42
        with pytest.raises(DaskExecutorError, match="distributed.comm.tls"):  # no credentials: one line
            list(DaskExecutor(scheduler=cluster.scheduler_address, connect_timeout=5).map_unordered(_add, [1]))
    finally:
        cluster.close()
