"""Execute every notebook here and store it with its outputs (figures visible on GitHub).

    python notebooks/execute.py
"""

import tempfile
from pathlib import Path

import nbformat
from nbclient import NotebookClient

for path in sorted(Path(__file__).parent.glob("*.ipynb")):
    nb = nbformat.read(path, as_version=4)
    with tempfile.TemporaryDirectory() as tmp:  # files a notebook writes go nowhere
        NotebookClient(nb, timeout=900, kernel_name="python3",
                       resources={"metadata": {"path": tmp}}).execute()
    nbformat.write(nb, path)
    print(f"{path.name}: executed and stored with outputs")
