-- scmg for Neovim (0.7 or later): `.scmg` files get the `scmg` filetype, `//` comments, and
-- `scmgc lsp` as their language server. Load it from your init.lua (`dofile("/path/to/scmg.lua")`)
-- or try it alone: `nvim -u editors/neovim/scmg.lua spec.scmg`. Set vim.g.scmgc_command to the
-- scmgc executable if it is not on the PATH (e.g. "/path/to/scmgc/.venv/bin/scmgc").
local group = vim.api.nvim_create_augroup("scmg", { clear = true })

vim.api.nvim_create_autocmd({ "BufRead", "BufNewFile" }, {
  group = group, pattern = "*.scmg",
  callback = function() vim.bo.filetype = "scmg" end,
})

vim.api.nvim_create_autocmd("FileType", {
  group = group, pattern = "scmg",
  callback = function(args)
    vim.bo[args.buf].commentstring = "// %s"
    local config = {
      name = "scmgc",
      cmd = { vim.g.scmgc_command or "scmgc", "lsp" },
      root_dir = vim.fn.fnamemodify(vim.api.nvim_buf_get_name(args.buf), ":p:h"),
      init_options = { expectCheck = vim.g.scmgc_expect_check ~= false,
                       maxDocumentSize = vim.g.scmgc_max_document_size }, -- nil: the server's 1 MB
    }
    if vim.lsp.start then -- 0.8+
      vim.lsp.start(config)
    else -- 0.7: one client per buffer
      vim.lsp.buf_attach_client(args.buf, vim.lsp.start_client(config))
    end
  end,
})
