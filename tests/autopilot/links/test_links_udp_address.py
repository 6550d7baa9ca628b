"""The autopilot's one address parser (links/udp.py), as its command line uses it."""

import argparse

import pytest

from autopilot.cli import build_parser
from autopilot.links.udp import AddressError, parse_address


def test_host_port_and_bare_port():
    assert parse_address("127.0.0.1:14550") == ("127.0.0.1", 14550)
    assert parse_address(":14560") == ("127.0.0.1", 14560)


@pytest.mark.parametrize("text", ["127.0.0.1", "127.0.0.1:x", "127.0.0.1:70000", ""])
def test_bad_addresses_are_refused_with_their_text(text):
    with pytest.raises(AddressError, match="HOST:PORT|port"):
        parse_address(text)
    assert issubclass(AddressError, ValueError) and issubclass(AddressError, argparse.ArgumentTypeError)


def test_the_command_line_names_the_bad_address(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--sim", "127.0.0.1:notaport"])
    assert "'127.0.0.1:notaport' is not HOST:PORT" in capsys.readouterr().err
