# Copyright 2026 The finger_synth Authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
docs/interfaces.md's call forms name the code's parameters in the code's order.

A call form such as ``run_node(name, make_node, table, args=None, run=None)`` whose argument
names are all parameters of a function or class of that name in ``finger_synth/`` must give
its positional ones at the positions the code has them: the document said
``run_node(name, make_node, args, run=None)`` while the third parameter was the node's
parameter table, so code written from it passed ``sys.argv`` as the table. Forms that use
other names (``finger_distance(fa, fb, path)``) are shorthand and not held.
"""

import ast
from collections import defaultdict
from pathlib import Path
import re

REPO = Path(__file__).resolve().parents[1]
# The order the document itself calls the old one, which save_model still accepts.
ALTERNATIVE_FORMS = {'save_model(path, model)'}


def _parameters():
    """Return name -> [positional and keyword parameter names] of every def and class."""
    found = defaultdict(list)
    for path in sorted((REPO / 'finger_synth').rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
            function = node if isinstance(node, ast.FunctionDef) else None
            if isinstance(node, ast.ClassDef):
                function = next((item for item in node.body if isinstance(item, ast.FunctionDef)
                                 and item.name == '__init__'), None)
            if function is not None:
                arguments = function.args
                names = [a.arg for a in arguments.posonlyargs + arguments.args
                         + arguments.kwonlyargs]
                found[node.name].append([n for n in names if n not in ('self', 'cls')])
    return found


def _call_forms(text):
    """Yield (form, name, [argument texts]) for each call form inside backticks."""
    for span in re.findall(r'`([^`]+)`', text):
        for match in re.finditer(r'([A-Za-z_][\w.]*)\(((?:[^()]|\([^()]*\))*)\)', span):
            arguments = [a.strip() for a in re.split(r',(?![^()\[\]]*[)\]])', match.group(2))]
            yield match.group(0), match.group(1).split('.')[-1], [a for a in arguments if a]


def misplaced_arguments(text, parameters):
    """Return the call forms of ``text`` that give a parameter at another position."""
    wrong = []
    for form, name, arguments in _call_forms(text):
        if name not in parameters or ' '.join(form.split()) in ALTERNATIVE_FORMS:
            continue
        names = [re.match(r'\**(\w*)', a).group(1) for a in arguments]
        positional = [(i, n) for i, (n, a) in enumerate(zip(names, arguments)) if '=' not in a]
        candidates = [p for p in parameters[name] if set(names) <= set(p)]
        if candidates and all(any(p.index(n) != i for i, n in positional) for p in candidates):
            code = ', '.join(candidates[0])
            wrong.append(f'{" ".join(form.split())}: the code has {name}({code})')
    return wrong


def test_interfaces_md_call_forms_give_parameters_where_the_code_has_them():
    text = (REPO / 'docs' / 'interfaces.md').read_text(encoding='utf-8')
    assert misplaced_arguments(text, _parameters()) == []


def test_a_skipped_parameter_is_found():
    parameters = {'run_node': [['name', 'make_node', 'table', 'args', 'run']]}
    assert misplaced_arguments('`run_node(name, make_node, args, run=None)`', parameters) == [
        'run_node(name, make_node, args, run=None): the code has '
        'run_node(name, make_node, table, args, run)']
    assert misplaced_arguments('`run_node(name, make_node, table, args=None)`', parameters) == []
    assert misplaced_arguments('`run_node(n, make, t)`', parameters) == []
