"""config/foxglove_layout.json: a Foxglove layout (configById + a split tree) that shows rrl_node's topics."""

import json

from conftest import CONFIG

LAYOUT = json.loads((CONFIG / 'foxglove_layout.json').read_text())


def leaves(tree):
    """The panel ids of a Foxglove layout tree (a panel id, or {first, second, direction, splitPercentage})."""
    if isinstance(tree, str):
        return [tree]
    assert tree['direction'] in ('row', 'column') and 0 < tree['splitPercentage'] < 100
    return leaves(tree['first']) + leaves(tree['second'])


def test_every_panel_of_the_tree_is_configured_and_every_configured_panel_is_in_the_tree():
    assert sorted(leaves(LAYOUT['layout'])) == sorted(LAYOUT['configById'])


def test_the_layout_opens_the_3d_panel_on_the_markers_the_joint_and_weight_plots_and_the_status():
    panels = LAYOUT['configById']
    kinds = {name.split('!')[0]: config for name, config in panels.items()}
    assert set(kinds) == {'3D', 'Plot', 'RawMessages'} and len(panels) == 4
    assert kinds['3D']['topics']['/rrl_node/markers'] == {'visible': True}
    plots = [c for n, c in panels.items() if n.startswith('Plot!')]
    paths = [p['value'] for c in plots for p in c['paths']]
    assert [p for p in paths if p.startswith('/joint_states.position[')] == [
        f'/joint_states.position[{i}]' for i in range(7)]
    assert [p for p in paths if p.startswith('/rrl_node/status.weights[')] == [
        f'/rrl_node/status.weights[{i}]' for i in range(7)]
    assert kinds['RawMessages']['topicPath'] == '/rrl_node/status'
