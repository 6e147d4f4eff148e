"""Run the demo with extra node parameters: demo_variant.py NODE.param=value ... -- demo args."""
import json, sys, argparse
from garment_insertion_ros.commands import demo

argv = sys.argv[1:]
split = argv.index('--')
overrides, rest = argv[:split], argv[split + 1:]
parser = argparse.ArgumentParser()
demo.add_arguments(parser)
args = parser.parse_args(rest)
checkpoint = demo.__dict__['run'].__globals__['Path']  # noqa
from garment_insertion_ros.nodes.dynamics_parameters import checkpoint_path
from pathlib import Path
out = Path(args.output); out.mkdir(parents=True, exist_ok=True)
d = demo.Demo(args, checkpoint_path(args.checkpoint), out)
for item in overrides:
    key, value = item.split('=', 1)
    node, param = key.split('.', 1)
    d.parameters[node][param] = json.loads(value)
print(d.parameters)
sys.exit(d.run())
