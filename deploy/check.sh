#!/usr/bin/env bash
# Checks the deployment files as far as a machine without Docker engine, Slurm or Kubernetes
# allows: every YAML parses; the Kubernetes manifests validate against the API schemas
# (kubernetes-validate, if installed); every script passes `bash -n` and shellcheck, the shell
# embedded in the manifests included; the systemd units pass `systemd-analyze verify`; the
# compose file passes `docker compose config` (or docker-compose v1); with COORDINATOR_BIN and
# WORKER_BIN set, the Slurm scripts run locally against the real binaries (slurm/local-smoke.sh).
# A missing tool is reported as skipped; a failing check makes the exit status non-zero.
# Tools: apt-get install -y shellcheck docker-compose; pip install pyyaml kubernetes-validate
set -euo pipefail

deploy="$(cd "$(dirname "$0")" && pwd)"
scratch="$(mktemp -d -t pulsefarm-deploy-check-XXXXXX)"
trap 'rm -rf "$scratch"' EXIT
passed=0
failed=0
skipped=0

pass() { passed=$((passed + 1)); echo "ok    $*"; }
fail() { failed=$((failed + 1)); echo "FAIL  $*"; }
skip() { skipped=$((skipped + 1)); echo "skip  $*"; }
check() {
    local name="$1"
    shift
    local log="$scratch/log"
    if "$@" >"$log" 2>&1; then pass "$name"; else fail "$name"; sed 's/^/      /' "$log"; fi
}

mapfile -t yaml_files < <(find "$deploy" -name '*.yaml' -o -name '*.yml' | sort)
mapfile -t scripts < <(find "$deploy" -name '*.sh' -o -name '*.sbatch' | sort)

# ---- YAML ----------------------------------------------------------------------------------
if python3 -c 'import yaml' 2>/dev/null; then
    for file in "${yaml_files[@]}"; do
        check "yaml parses: ${file#"$deploy"/}" python3 -c '
import sys, yaml
try:
    with open(sys.argv[1]) as f:
        documents = [d for d in yaml.safe_load_all(f) if d is not None]
except yaml.YAMLError as error:
    sys.exit(str(error))
if not documents:
    sys.exit("no YAML document in " + sys.argv[1])' "$file"
    done
else
    skip "yaml: python3 has no PyYAML (pip install pyyaml)"
fi

# ---- Kubernetes schemas --------------------------------------------------------------------
if command -v kubernetes-validate >/dev/null; then
    for file in "$deploy"/kubernetes/*.yaml; do
        check "kubernetes schema 1.30: ${file#"$deploy"/}" kubernetes-validate --quiet --strict -k 1.30.0 "$file"
    done
else
    skip "kubernetes schemas: kubernetes-validate not installed (pip install kubernetes-validate)"
fi

# ---- shell ---------------------------------------------------------------------------------
# The `bash -c` programs inside the manifests are scripts too.
embedded=()
if python3 -c 'import yaml' 2>/dev/null; then
    mapfile -t embedded < <(python3 - "$scratch" "$deploy"/kubernetes/*.yaml <<'PY'
import os, sys, yaml
out = sys.argv[1]
for path in sys.argv[2:]:
    with open(path) as f:
        for document in yaml.safe_load_all(f):
            spec = ((document or {}).get("spec") or {}).get("template", {}).get("spec", {})
            for container in spec.get("initContainers", []) + spec.get("containers", []):
                line = (container.get("command") or []) + (container.get("args") or [])
                if line[:2] == ["bash", "-c"]:
                    name = os.path.join(out, os.path.basename(path) + "." + container["name"] + ".sh")
                    with open(name, "w") as script:
                        script.write("#!/usr/bin/env bash\n" + line[2])
                    print(name)
PY
    )
fi
for file in "${scripts[@]}" "${embedded[@]}"; do
    label="${file#"$deploy"/}"
    label="${label#"$scratch"/}"
    check "bash -n: $label" bash -n "$file"
    if command -v shellcheck >/dev/null; then
        check "shellcheck: $label" shellcheck --shell=bash "$file"
    fi
done
command -v shellcheck >/dev/null || skip "shellcheck: not installed (apt-get install -y shellcheck)"

# ---- systemd -------------------------------------------------------------------------------
# verify wants the ExecStart binaries to exist: point them at stand-ins in a scratch copy.
if command -v systemd-analyze >/dev/null; then
    mkdir -p "$scratch/bin" "$scratch/units"
    cp "$(type -P true)" "$scratch/bin/coordinator"
    cp "$(type -P true)" "$scratch/bin/worker"
    for unit in "$deploy"/systemd/*.service; do
        sed "s|/usr/local/bin/|$scratch/bin/|g" "$unit" >"$scratch/units/$(basename "$unit")"
    done
    # A template is verified through one of its instances.
    cp "$scratch/units/pulsefarm-worker@.service" "$scratch/units/pulsefarm-worker@1.service"
    # verify only warns about a setting it cannot parse: any output counts as a failure.
    verify_quietly() {
        local output status=0
        output="$(systemd-analyze verify "$1" 2>&1)" || status=$?
        echo "$output"
        [[ $status -eq 0 && -z "$output" ]]
    }
    check "systemd-analyze verify: pulsefarm-coordinator.service" \
        verify_quietly "$scratch/units/pulsefarm-coordinator.service"
    check "systemd-analyze verify: pulsefarm-worker@.service (as @1)" \
        verify_quietly "$scratch/units/pulsefarm-worker@1.service"
else
    skip "systemd units: systemd-analyze not available"
fi

# ---- docker compose ------------------------------------------------------------------------
# `config` resolves and validates the file without an engine; build and run need one.
compose=()
if docker compose version >/dev/null 2>&1; then
    compose=(docker compose)
elif command -v docker-compose >/dev/null; then
    compose=(docker-compose)
fi
if [[ ${#compose[@]} -gt 0 ]]; then
    check "${compose[*]} config: docker/compose.yaml" \
        "${compose[@]}" --project-directory "$deploy/docker" -f "$deploy/docker/compose.yaml" config --quiet
else
    skip "compose: neither 'docker compose' nor docker-compose (apt-get install -y docker-compose)"
fi
# ---- the Slurm scripts with real binaries -----------------------------------------------------
if [[ -n "${COORDINATOR_BIN:-}" && -n "${WORKER_BIN:-}" ]]; then
    check "slurm scripts run locally (slurm/local-smoke.sh)" bash "$deploy/slurm/local-smoke.sh" "$COORDINATOR_BIN" "$WORKER_BIN"
else
    skip "slurm scripts run locally: set COORDINATOR_BIN and WORKER_BIN to run slurm/local-smoke.sh"
fi
skip "docker build/run and Slurm/Kubernetes runs: no engine, scheduler or cluster here"

echo "deploy/check.sh: $passed passed, $failed failed, $skipped skipped"
[[ $failed -eq 0 ]]
