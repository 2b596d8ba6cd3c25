"""The experimenter's single-key commands for real sessions."""

import os

from hitl_study.operators.human import TerminalExperimenter
from hitl_study.study.apparatus import Command


def test_keys_become_commands_and_p_toggles_pause():
    read_fd, write_fd = os.pipe()
    with os.fdopen(read_fd) as stream:
        experimenter = TerminalExperimenter(stream)
        assert experimenter.poll() == []
        os.write(write_fd, b"pxp")
        assert experimenter.poll() == [Command.PAUSE, Command.RESUME]
        os.write(write_fd, b"srqkaf")
        assert experimenter.poll() == [Command.SUCCESS, Command.RESET_REQUIRED,
                                       Command.RESET_REQUESTED, Command.SKIP, Command.ABORT,
                                       Command.FAILURE]
        os.close(write_fd)
        experimenter.restore()
