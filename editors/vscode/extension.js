// Starts `scmgc lsp` (the command and arguments are settings) as the language server of .scmg
// files, and of YAML specs (*.scmg.yaml) for the front end's diagnostics.
const vscode = require("vscode");
const { LanguageClient, TransportKind } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const config = vscode.workspace.getConfiguration("scmg");
  const serverOptions = {
    command: config.get("server.command", "scmgc"),
    args: config.get("server.args", ["lsp"]),
    transport: TransportKind.stdio,
  };
  const clientOptions = {
    documentSelector: [
      { scheme: "file", language: "scmg" },
      { scheme: "file", pattern: "**/*.scmg.{yaml,yml}" },
    ],
    initializationOptions: {
      expectCheck: config.get("expectCheck", true),
      expectCheckTimeout: config.get("expectCheckTimeout", 20),
      maxDocumentSize: config.get("maxDocumentSize", 1000000),
    },
    synchronize: { configurationSection: "scmg" },
  };
  client = new LanguageClient("scmg", "scmg language server", serverOptions, clientOptions);
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
