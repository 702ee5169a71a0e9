import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# The core is importable straight from the source tree (no ROS graph needed).
sys.path.insert(0, os.path.join(ROOT, "src", "orbit_opt_nodes"))
