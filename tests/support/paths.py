"""Where the tests find the repository, its install and their data files."""
import os

SUPPORT = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(SUPPORT))
INSTALL = os.path.join(ROOT, "ros_ws", "install")
DATA = os.path.join(SUPPORT, "data")
