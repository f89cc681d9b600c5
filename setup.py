# Used by catkin_python_setup() only; do not run it by hand.
from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import find_packages, setup

# Every subpackage of src/dual_arm_htn (htn, perception, sim, executive, ros, benchmark, ...): the
# devel space reaches them through the top package's path, the install space gets only those listed.
setup(**generate_distutils_setup(packages=find_packages("src"), package_dir={"": "src"}))
