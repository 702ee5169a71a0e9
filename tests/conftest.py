"""The tests mirror the package: core/<package>/ (ROS-free, no graph), ros/ (real processes),
workspace/ (set-up); shared helpers and data in support/, importable by their module names. No
test module imports another."""
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
# The core is importable straight from the source tree (no ROS graph needed).
sys.path.insert(0, os.path.join(ROOT, "src", "orbit_opt_nodes"))
sys.path.insert(0, os.path.join(HERE, "support"))
