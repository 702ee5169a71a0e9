"""Where the tests find the repository, its install and their data files."""
import os

SUPPORT = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(SUPPORT))
INSTALL = os.path.join(ROOT, "ros_ws", "install")
DATA = os.path.join(SUPPORT, "data")
# the Fast DDS profile that the multihost modes load (installed from config/)
LOSSY_LINKS_PROFILE = os.path.join(INSTALL, "orbit_opt_nodes", "share", "orbit_opt_nodes",
                                   "config", "fastdds_lossy_links.xml")
