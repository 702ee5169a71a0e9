"""Issue 13: which DDS security the Fast DDS in our wheels supports, measured (README,
"Multi-host deployment"). If a wheel update brings the security plugins, this fails and
the README must be updated (and SROS2 tested for real)."""
import shutil
import subprocess
import sys

import pytest

import rosutil

PROBE = """
import rclpy
rclpy.init(args=["--ros-args", "--enclave", "/orbit"])
try:
    rclpy.create_node("secure_probe")
    print("CREATED")
except Exception as exc:
    print("FAILED", exc)
"""


@pytest.mark.skipif(shutil.which("openssl") is None, reason="no openssl to make a keystore")
@pytest.mark.parametrize("strategy", ["Enforce", "Permissive"])
def test_sros2_is_not_available_in_these_wheels(tmp_path, strategy):
    enclave = tmp_path / "enclaves" / "orbit"
    enclave.mkdir(parents=True)
    subprocess.run(["openssl", "req", "-x509", "-newkey", "ec", "-pkeyopt",
                    "ec_paramgen_curve:prime256v1", "-nodes", "-keyout", "key.pem", "-out",
                    "cert.pem", "-days", "2", "-subj", "/CN=orbit"], cwd=enclave, check=True,
                   capture_output=True)
    for name in ("identity_ca.cert.pem", "permissions_ca.cert.pem"):
        shutil.copy(enclave / "cert.pem", enclave / name)
    for name in ("governance.p7s", "permissions.p7s"):
        (enclave / name).write_text("not signed: the plugins are never reached\n")
    env = rosutil.ros_env({"ROS_SECURITY_ENABLE": "true", "ROS_SECURITY_STRATEGY": strategy,
                           "ROS_SECURITY_KEYSTORE": str(tmp_path)})
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True,
                         timeout=60).stdout
    assert "FAILED" in out and "doesn't have the security libraries" in out, out
