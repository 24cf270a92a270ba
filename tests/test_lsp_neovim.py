"""A real editor as the client: headless Neovim's built-in LSP client starts `scmgc lsp`, opens a
broken spec, and `vim.diagnostic.get()` reports the CLI's diagnostic. Skipped only where Neovim
is not installed (CI installs Debian's `neovim`)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.editor, pytest.mark.external]  # Neovim (docs/testing.md)

ROOT = Path(__file__).resolve().parent.parent
PROBE = """
local client = vim.lsp.start_client({
  name = "scmgc", cmd = { _G.python, "-m", "scmgc.cli", "lsp" },
  root_dir = vim.fn.fnamemodify(_G.spec, ":h"), init_options = { expectCheck = false },
})
vim.cmd("edit " .. _G.spec)
vim.lsp.buf_attach_client(0, client)
vim.wait(60000, function() return #vim.diagnostic.get(0) > 0 end, 50)
local found = {}
for _, d in ipairs(vim.diagnostic.get(0)) do
  table.insert(found, { lnum = d.lnum, col = d.col, end_col = d.end_col, severity = d.severity, message = d.message })
end
local f = io.open(_G.out, "w")
f:write(vim.fn.json_encode(found))
f:close()
vim.cmd("qa!")
"""


@pytest.mark.skipif(shutil.which("nvim") is None, reason="Neovim (nvim) is not installed; CI installs Debian's neovim")
def test_neovim_reports_the_diagnostic(tmp_path: Path) -> None:
    spec = tmp_path / "broken.scmg"
    spec.write_text("scmg m\nconst n = 1\nlabel a = n == 1\n", encoding="utf-8")
    (tmp_path / "probe.lua").write_text(PROBE, encoding="utf-8")
    out = tmp_path / "diagnostics.json"
    setup = f"lua _G.python = {json.dumps(sys.executable)}; _G.spec = {json.dumps(str(spec))}; _G.out = {json.dumps(str(out))}"
    subprocess.run(["nvim", "--headless", "--clean", "-c", setup, "-c", f"luafile {tmp_path / 'probe.lua'}"],
                   cwd=ROOT, timeout=120, check=True, capture_output=True)
    assert json.loads(out.read_text(encoding="utf-8")) == [{
        "lnum": 2, "col": 13, "end_col": 14, "severity": 1,
        "message": "equality is written with a single `=`\nhint: PRISM's operators: `=`, `!=`, `<`, `<=`, `>`, `>=` (found `=`)",
    }]
