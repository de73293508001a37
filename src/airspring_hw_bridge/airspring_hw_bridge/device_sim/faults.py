"""The device simulator's fault language: what `--fault KIND[:key=value,...]` switches on.

Faults (--fault KIND[:key=value,...], repeatable), each starting at `at_step` (when the machine
takes that step) or `at_time` (s after start; default 0) and lasting `duration` s (default: for
good, drop: `down` s, default 1):
  drop        close every connection at once (the reply to the triggering command is lost) and
              refuse connections for `down` s
  freeze      register=NAME: the register keeps its value
  nan         register=NAME: the register reads NaN (float formats; all ones otherwise)
  value       register=NAME,value=X: the register reads X (e.g. out of the device's range)
  slow        delay=S: every reply is delayed S seconds
"""

import math
from dataclasses import dataclass
from typing import Optional

FAULT_KINDS = ('drop', 'freeze', 'nan', 'value', 'slow')


@dataclass
class Fault:
    """One fault switch; see the module docstring."""

    kind: str
    register: str = ''
    value: float = math.nan
    delay: float = 0.0
    down: float = 1.0
    at_step: Optional[int] = None
    at_time: float = 0.0
    duration: float = math.inf
    started: Optional[float] = None
    fired: bool = False

    @classmethod
    def parse(cls, text: str) -> 'Fault':
        """`KIND[:key=value,...]`, e.g. `drop:at_step=50,down=2` or `nan:register=force`."""
        kind, _, rest = text.partition(':')
        kind = kind.strip()
        if kind not in FAULT_KINDS:
            raise ValueError(f'unknown fault {kind!r} (known: {", ".join(FAULT_KINDS)})')
        fault = cls(kind)
        for item in filter(None, (s.strip() for s in rest.split(','))):
            key, eq, val = item.partition('=')
            if not eq:
                raise ValueError(f'fault {text!r}: expected key=value, got {item!r}')
            key = key.strip()
            try:
                if key == 'register':
                    fault.register = val.strip()
                elif key == 'at_step':
                    fault.at_step = int(val)
                elif key in ('value', 'delay', 'down', 'at_time', 'duration'):
                    setattr(fault, key, float(val))
                else:
                    raise ValueError(f'fault {text!r}: unknown key {key!r}')
            except ValueError as exc:
                if 'unknown key' in str(exc):
                    raise
                raise ValueError(f'fault {text!r}: {key} must be a number, got {val!r}') \
                    from None
        # Times and counts that mean something: a NaN, a negative or an endless one would
        # switch the fault on never, at once or for good without saying so.
        for key, value, ok, rule in (
                ('at_step', fault.at_step, fault.at_step is None or fault.at_step >= 0,
                 'an integer >= 0'),
                ('at_time', fault.at_time, 0.0 <= fault.at_time < math.inf, '>= 0 s, finite'),
                ('down', fault.down, 0.0 < fault.down < math.inf, '> 0 s, finite'),
                ('duration', fault.duration, fault.duration > 0.0, '> 0 s (inf: for good)'),
                ('delay', fault.delay, 0.0 <= fault.delay < math.inf, '>= 0 s, finite')):
            if not ok:
                raise ValueError(f'fault {text!r}: {key} must be {rule}, got {value}')
        if kind in ('freeze', 'nan', 'value') and not fault.register:
            raise ValueError(f'fault {kind} needs register=NAME')
        if kind == 'value' and not math.isfinite(fault.value) and 'value=' not in rest:
            raise ValueError('fault value needs value=X')
        if kind == 'slow' and not fault.delay > 0:
            raise ValueError('fault slow needs delay=S (seconds, > 0)')
        return fault

    def active(self, now: float, t0: float, machine_step: int) -> bool:
        """Whether the fault is on at wall time `now` (server started at `t0`)."""
        if self.started is None:
            due = (machine_step >= self.at_step if self.at_step is not None
                   else now - t0 >= self.at_time)
            if not due:
                return False
            self.started = now
        return now - self.started < self.duration
