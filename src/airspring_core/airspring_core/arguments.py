"""Command-line parsing shared by the project's executables (no rclpy).

argparse reports a bad argument with the whole usage block and then the error. The project's
rule is one line on stderr and exit code 2: :class:`ArgumentParser` prints the error alone, with
the subcommand's name and where to read its usage.
"""

import argparse
import sys

EXIT_USAGE = 2


class ArgumentParser(argparse.ArgumentParser):
    """argparse's parser with one-line errors: ``<prog>: error: <message> (<prog> --help)``,
    exit code 2. Subparsers made with ``add_subparsers`` are of this class too."""

    def error(self, message: str):
        text = ' '.join(str(message).split())
        print(f'{self.prog}: error: {text} ({self.prog} --help)', file=sys.stderr)
        sys.exit(EXIT_USAGE)


def port(text: str) -> int:
    """A TCP port 0..65535 (0: any free one), for argparse's `type`."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'a TCP port must be an integer 0..65535, got {text!r}')
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f'a TCP port must be 0..65535, got {value}')
    return value
