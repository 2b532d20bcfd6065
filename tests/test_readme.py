"""The README's example runs, and the README keeps exactly two commands."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_python_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "the README shows a Python example"
    namespace: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), namespace)
    result, world = namespace["result"], namespace["world"]
    assert result.expert_is_optimal
    assert int(result.reward.argmax()) == world.goal_state


def test_readme_has_exactly_two_commands_at_the_top():
    text = README.read_text()
    top = text.split("## What is where")[0]
    commands = re.findall(r"```bash\n(.*?)```", top, flags=re.S)
    assert [c.strip().split("#")[0].strip() for c in commands] == [
        "bash scripts/build.sh",
        "bash scripts/test.sh",
    ]
