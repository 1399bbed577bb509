"""The sweep's dask cluster is not open to the network, nor to other processes on this machine."""

import os
import subprocess
import sys

import psutil
import pytest

from coupling.case import CaseError
from coupling.sweep import _is_loopback, _local_cluster, scheduler_security


def _listening(pids):
    return [c.laddr for c in psutil.net_connections("inet") if c.status == psutil.CONN_LISTEN and c.pid in pids]


OUTSIDER = """
import os, sys
from dask.distributed import Client
from distributed.security import Security
address, kind = sys.argv[1], sys.argv[2]
if kind == "none":
    security = Security()
elif kind == "own":
    security = Security.temporary()
else:  # PEM files: ca cert key
    ca, cert, key = sys.argv[3:6]
    security = Security(tls_ca_file=ca, tls_client_cert=cert, tls_client_key=key, require_encryption=True)
try:
    with Client(address, security=security, timeout=5) as c:
        c.submit(os.getpid).result(timeout=5)
except Exception as exc:
    print("refused", type(exc).__name__)
    sys.exit(0)
print("joined")
"""


def _refused(address, kind, *files):
    """Does another process, with the credentials ``kind`` names, fail to join ``address``?"""
    r = subprocess.run([sys.executable, "-c", OUTSIDER, address, kind, *map(str, files)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.split()[:1] in (["refused"], ["joined"]), r.stderr
    return r.stdout.startswith("refused")


@pytest.fixture(scope="module")
def local():
    client, cluster = _local_cluster(1)
    yield client, cluster
    client.close()
    cluster.close()


def test_local_cluster_listens_on_loopback_only(local, capsys):
    client, cluster = local
    pids = {os.getpid(), *(p.pid for p in psutil.Process().children(recursive=True))}
    addresses = _listening(pids)
    assert addresses, "no listening socket found: the check would pass vacuously"
    assert all(a.ip == "127.0.0.1" for a in addresses), addresses
    assert cluster.scheduler_address.startswith("tls://127.0.0.1:")
    assert cluster.dashboard_link.startswith("http://127.0.0.1:")
    assert client.submit(sum, [1, 2]).result() == 3  # the sweep's own client works


def test_the_dashboard_address_is_printed(capsys):
    client, cluster = _local_cluster(1)
    try:
        assert f"dashboard at {cluster.dashboard_link}" in capsys.readouterr().err
    finally:
        client.close()
        cluster.close()


def test_another_process_cannot_join_the_local_cluster(local):
    _, cluster = local
    tls = cluster.scheduler_address
    assert _refused(tls, "none")  # no certificate
    assert _refused(tls, "own")  # a certificate of its own
    assert _refused(tls.replace("tls://", "tcp://"), "none")  # plain tcp


def test_a_tls_scheduler_is_reached_with_the_pem_files(tmp_path):
    from dask.distributed import LocalCluster
    from distributed.security import Security
    temp = Security.temporary()  # PEM text in memory: written out as a user's files would be
    ca = tmp_path / "ca.pem"
    ca.write_text(temp.tls_ca_file)
    key = tmp_path / "key.pem"
    key.write_text(temp.tls_client_key)
    cert = tmp_path / "cert.pem"
    cert.write_text(temp.tls_client_cert)
    server = Security(tls_ca_file=str(ca), tls_scheduler_cert=str(cert), tls_scheduler_key=str(key),
                      tls_worker_cert=str(cert), tls_worker_key=str(key), tls_client_cert=str(cert),
                      tls_client_key=str(key), require_encryption=True)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, host="127.0.0.1",
                      dashboard_address=None, security=server) as c:
        assert scheduler_security(ca, cert, key).require_encryption
        assert not _refused(c.scheduler_address, "pem", ca, cert, key)
        assert _refused(c.scheduler_address, "none")


@pytest.mark.parametrize("files, key", [((None, "c", "k"), "--tls-ca-file"), (("a", None, "k"), "--tls-cert")])
def test_tls_files_go_together(tmp_path, files, key):
    paths = [None if f is None else tmp_path / f for f in files]
    for p in paths:
        if p is not None:
            p.write_text("x")
    with pytest.raises(CaseError, match=key):
        scheduler_security(*paths)


def test_a_missing_tls_file_is_named(tmp_path):
    (tmp_path / "c").write_text("x")
    (tmp_path / "k").write_text("x")
    with pytest.raises(CaseError, match="--tls-ca-file"):
        scheduler_security(tmp_path / "nope.pem", tmp_path / "c", tmp_path / "k")


def test_loopback_addresses_are_told_from_others():
    assert _is_loopback("127.0.0.1:8786") and _is_loopback("localhost:8786") and _is_loopback("[::1]:8786")
    assert not _is_loopback("192.0.2.7:8786")  # a literal address: no lookup leaves the machine
