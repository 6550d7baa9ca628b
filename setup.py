from setuptools import find_packages, setup

setup(packages=find_packages(include=["autopilot*", "sitl*", "simwire*", "tools*"]) + ["auvpilot_params"],
      package_dir={"auvpilot_params": "params"})
