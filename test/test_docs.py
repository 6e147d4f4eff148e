"""The README's parameter tables are the nodes' own declarations (regenerate with
``python -m garment_insertion_ros.docs_parameters --write README.md``)."""
from pathlib import Path

from garment_insertion_ros.docs_parameters import BEGIN, END, parameter_tables, replace_block

README = Path(__file__).resolve().parents[1] / 'README.md'


def test_readme_parameter_tables_match_the_node_declarations():
    text = README.read_text()
    assert BEGIN in text and END in text
    assert replace_block(text, parameter_tables()) == text, \
        'README parameter tables are stale: run python -m garment_insertion_ros.docs_parameters --write README.md'
