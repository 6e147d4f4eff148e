"""The README's parameter tables, generated from the nodes' own ``PARAMETERS`` declarations.

``python -m garment_insertion_ros.docs_parameters --write README.md`` rewrites the block between the
``<!-- parameters:begin -->`` and ``<!-- parameters:end -->`` markers; a test checks the README is current,
so the documentation cannot drift from what the nodes declare.
"""
import argparse
import importlib
import sys

NODES = ('fake_robot_node', 'arm_bridge_node', 'perception_node', 'dynamics_node', 'mpc_node', 'bag_player_node')
BEGIN, END = '<!-- parameters:begin -->', '<!-- parameters:end -->'


def _range(spec):
    if spec.choices:
        return 'one of ' + ', '.join(str(c) for c in spec.choices)
    if spec.min is None and spec.max is None:
        return ''
    low = '' if spec.min is None else spec.min
    high = '' if spec.max is None else spec.max
    return f'[{low}, {high}]'


def _cell(text):
    return str(text).replace('|', '\\|').replace('\n', ' ')


def parameter_tables():
    lines = []
    for node in NODES:
        module = importlib.import_module(f'garment_insertion_ros.nodes.{node}')
        lines += [f'#### {node}', '', '| parameter | default | range | description |', '|---|---|---|---|']
        for spec in module.PARAMETERS:
            default = spec.default if spec.default != '' else '""'
            flag = ' (read-only)' if spec.read_only else ''
            lines.append(f'| `{spec.name}` | `{_cell(default)}` | {_cell(_range(spec))} | '
                         f'{_cell(spec.description)}{flag} |')
        lines.append('')
    return '\n'.join(lines)


def replace_block(text, block):
    start, end = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[:start] + '\n' + block + text[end:]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--write', metavar='README', help='rewrite the marked block of this file')
    args = parser.parse_args(argv)
    block = parameter_tables()
    if not args.write:
        print(block)
        return 0
    with open(args.write) as f:
        text = f.read()
    with open(args.write, 'w') as f:
        f.write(replace_block(text, block))
    return 0


if __name__ == '__main__':
    sys.exit(main())
