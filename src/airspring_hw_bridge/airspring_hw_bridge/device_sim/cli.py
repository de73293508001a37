"""The `device_sim` executable (also `airspring device-sim`): arguments to a running simulator."""

import sys

from airspring_core.parameters import (HW_PARAMETERS, REGULATOR_PARAMETERS, RIG_PARAMETERS,
                                       SPRING_PARAMETERS, resolve, table_by_name)
from airspring_hw_bridge.device_sim.simulator import DEFAULT_PORT, serve

# What the devices simulate: the spring, rig and regulator physics and the register map.
DEVICE_PARAMETERS = table_by_name(SPRING_PARAMETERS, RIG_PARAMETERS, REGULATOR_PARAMETERS,
                                  HW_PARAMETERS)


def main(argv=None) -> int:
    """The `device_sim` executable (`airspring device-sim --case ...` resolves a case into
    `--set` items and runs this); a bad argument is one line on stderr and exit code 2."""
    from airspring_core.arguments import ArgumentParser, port

    ap = ArgumentParser(prog='device_sim', description='Modbus TCP simulator of the '
                                 'test machine and the pressure regulator (docs/hardware.md)')
    ap.add_argument('--set', action='append', default=[], metavar='KEY=VALUE',
                    help='spring, rig, regulator or hw parameter (repeatable), SI units')
    ap.add_argument('--host', default='127.0.0.1', help='address to listen on')
    ap.add_argument('--port', type=port, default=DEFAULT_PORT, help='TCP port (0 = any free)')
    ap.add_argument('--map', metavar='FILE', help='register map YAML (default: the packaged map)')
    ap.add_argument('--fault', action='append', default=[], metavar='KIND[:KEY=VALUE,...]',
                    help='fault switch (repeatable): drop, freeze, nan, value, slow')
    ap.add_argument('--log', metavar='FILE', help='command log, JSON lines')
    args = ap.parse_args(argv)
    try:
        values = {}
        for item in args.set:
            key, sep, text = item.partition('=')
            if not sep or key not in DEVICE_PARAMETERS:
                raise ValueError(f'--set {item!r}: expected KEY=VALUE with KEY one of '
                                 f'{", ".join(sorted(DEVICE_PARAMETERS))}')
            values[key] = DEVICE_PARAMETERS[key].parse(text)
        params = resolve(DEVICE_PARAMETERS, values)
        return serve(params, host=args.host, port=args.port, regmap=args.map or params['hw.map'],
                     faults=args.fault, log=args.log)
    except KeyboardInterrupt:
        return 130
    except (ValueError, OSError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f'device_sim: error: {msg}', file=sys.stderr)
        return 2


if __name__ == '__main__':  # pragma: no cover
    sys.exit(main())
