"""Python packaging for catkin: the library in src/friction_walk (see catkin_python_setup)."""

from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(
    packages=["friction_walk", "friction_walk.model", "friction_walk.sim", "friction_walk.ros"],
    package_dir={"": "src"},
    package_data={"friction_walk": ["py.typed"]},
))
