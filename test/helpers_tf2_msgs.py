"""A messages-only tf2_msgs for the tests (TFMessage, TF2Error; TEST-ONLY), built by
helpers_msg_packages from test/ros_packages/tf2_msgs and the Jazzy definitions in
vehicle_sim/msg_definitions: PyPI has no tf2_msgs wheel, so a pip-only venv cannot publish or
subscribe /tf over DDS.

    unavailable() -> str | None    why it cannot be built here (one line), None when it can
    build() -> Prefix              the install prefix (built if not yet cached)
    Prefix.env(base)               an environment whose processes import tf2_msgs
    Prefix.imported()              context manager: tf2_msgs.msg importable in this process
"""
from __future__ import annotations

import contextlib

import helpers_msg_packages

NAME = 'tf2_msgs'
MESSAGES = helpers_msg_packages.PACKAGES[NAME].messages


class Prefix(helpers_msg_packages.Prefix):
    @contextlib.contextmanager
    def imported(self):
        with super().imported() as modules:
            yield modules[NAME]


def unavailable() -> str | None:
    return helpers_msg_packages.unavailable(NAME)


def build() -> Prefix:
    return Prefix(helpers_msg_packages.build(NAME).path, (NAME,))


def msg_text(name: str) -> str:
    return helpers_msg_packages.PACKAGES[NAME].msg_text(name)
