"""Model registry: name -> constructor from the ``architecture`` section of config/dynamics.yaml."""
from garment_insertion_ros.dynamics.argcn import ARGCN
from garment_insertion_ros.dynamics.baselines import LGDEC, TwoBranchPointNet

MODEL_NAMES = ('argcn', 'argcn3rel', 'lgdec', 'pointnet')
DISPLAY_NAMES = {'argcn': 'ARGCN', 'argcn3rel': 'ARGCN-3REL', 'lgdec': 'LG-DEC', 'pointnet': 'PointNet'}


def build_model(name, architecture):
    a = dict(architecture)
    if name == 'argcn':
        return ARGCN(a['latent'], a['layers'], a['heads'], a['attention_epsilon'], action_as_relation=False)
    if name == 'argcn3rel':
        return ARGCN(a['latent'], a['layers'], a['heads'], a['attention_epsilon'], action_as_relation=True)
    if name == 'lgdec':
        return LGDEC(a['latent'], a['layers'])
    if name == 'pointnet':
        return TwoBranchPointNet(tuple(a['point_channels']), tuple(a['head_channels']))
    raise ValueError(f'unknown model {name!r}; known: {MODEL_NAMES}')
