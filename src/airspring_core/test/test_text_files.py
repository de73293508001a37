"""A CSV input that is not text is refused naming the file and the byte (it was only
"'utf-8' codec can't decode byte 0xff in position 0", naming nothing)."""

import pytest

from airspring_core import loads, roads
from airspring_core.specimens.tabulated import TabulatedBellows


@pytest.mark.parametrize('read,what', [
    (lambda p: loads.read_csv_columns(p, ('time_s', 'force_N')), 'profile'),
    (roads.read_profile, 'road_profile'),
    (TabulatedBellows.from_csv, 'table'),
], ids=['load-profile', 'road-profile', 'bellows-table'])
def test_a_binary_file_is_refused_naming_it(tmp_path, read, what):
    path = tmp_path / 'p.csv'
    path.write_bytes(b'time_s,force_N\n0,1\n\xff\xfe,2\n')
    with pytest.raises(ValueError) as err:
        read(str(path))
    assert str(err.value) == f"{what} '{path}' is not a text (UTF-8) file: it holds the byte 0xff"
