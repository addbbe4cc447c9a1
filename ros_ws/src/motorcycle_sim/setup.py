"""The package's metadata, data files and commands are in setup.cfg."""

from setuptools import setup

setup()
