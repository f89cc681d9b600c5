# Used by catkin_python_setup() only; do not run it by hand.
from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(packages=["dual_arm_htn"], package_dir={"": "src"}))
