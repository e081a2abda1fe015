# Bad plan files and the one line `tamp-tether validate SCENARIO FILE` and
# `tamp-tether view FILE` must print on stderr for each: after
# "tamp-tether <command>: <path to the file>", the text `message` (a substring),
# with the exit code `exit`. tests/test_bad_plans.py runs them all; it also makes
# bad variants of a real plan (trajectories, samples, actions, statuses, the
# scenario's content_hash), which are too large to keep here.
#
# Most files are variants of a `no_plan` file (a run that found no plan): the
# smallest complete plan file.
empty.json: {exit: 2, message: '(file): expected a JSON plan file, got an empty file'}
whitespace.json: {exit: 2, message: '(file): expected a JSON plan file, got an empty file'}
binary.json: {exit: 2, message: '(file): expected a JSON plan file (UTF-8 text), got binary data (NUL bytes)'}
latin1.json: {exit: 2, message: '(file): expected a JSON plan file (UTF-8 text), got bytes that are not UTF-8 (0xe9 at byte 387)'}
utf16.json: {exit: 2, message: '(file): expected a JSON plan file (UTF-8 text), got UTF-16 or UTF-32 text'}
not_json.json: {exit: 2, message: '(file): expected a JSON plan file, got invalid JSON (Expecting value at line 1 column 1)'}
scenario_yaml.json: {exit: 2, message: '(file): expected a JSON plan file, got invalid JSON (Expecting value at line 1 column 1)'}
trailing_garbage.json: {exit: 2, message: '(file): expected a JSON plan file, got invalid JSON (Extra data at line 22 column 1)'}
truncated.json: {exit: 2, message: '(file): expected a JSON plan file, got a text that ends early, a truncated file? (Unterminated string starting at line 11 column 3)'}
truncated_in_string.json: {exit: 2, message: '(file): expected a JSON plan file, got a text that ends early, a truncated file?'}
deep_nesting.json: {exit: 2, message: '(file): expected a JSON plan file, got arrays or objects nested too deeply'}
huge_integer_seed.json: {exit: 2, message: '(file): expected a JSON plan file, got invalid JSON (Exceeds the limit (4300 digits) for integer string conversion)'}
top_array.json: {exit: 2, message: '(top level): expected a JSON object (a tamp-tether plan), got an array of 0 items'}
top_string.json: {exit: 2, message: '(top level): expected a JSON object (a tamp-tether plan), got the string "a plan"'}
no_format.json: {exit: 2, message: 'format: expected "tamp-tether-plan/1", got no such key (not a plan file?)'}
format_v2.json: {exit: 2, message: 'format: expected "tamp-tether-plan/1", got the string "tamp-tether-plan/2"'}
nan_seed.json: {exit: 2, message: 'seed: expected a seed (an integer from 0 to 2^32 - 1), got NaN'}
negative_seed.json: {exit: 2, message: 'seed: expected a seed (an integer from 0 to 2^32 - 1), got -1'}
infinity_in_run.json: {exit: 2, message: 'run.wall_time: expected a finite number, got Infinity'}
overflow_in_run.json: {exit: 2, message: 'run.wall_time: expected a finite number, got Infinity'}
run_not_object.json: {exit: 2, message: 'run: expected an object (the run''s wall-clock figures), got the string "yesterday"'}
missing_reason.json: {exit: 2, message: 'reason: expected a non-empty string, got nothing (the key is missing)'}
empty_reason.json: {exit: 2, message: 'reason: expected a non-empty string, got the string ""'}
timeout_without_reason.json: {exit: 2, message: 'reason: expected a non-empty string, got nothing (the key is missing)'}
zero_hash.json: {exit: 2, message: 'scenario.content_hash: expected the sha256 of the scenario''s content (64 lowercase hex digits, not all zero), got the string "000000'}
empty_hash.json: {exit: 2, message: 'scenario.content_hash: expected the sha256 of the scenario''s content (64 lowercase hex digits, not all zero), got the string ""'}
short_hash.json: {exit: 2, message: 'scenario.content_hash: expected the sha256 of the scenario''s content (64 lowercase hex digits, not all zero), got the string "4ef52eada9ed"'}
scenario_not_object.json: {exit: 2, message: 'scenario: expected the scenario (name, file, content_hash), got the string "task_iii"'}
unknown_status.json: {exit: 2, message: 'status: expected one of "success", "cable_collision", "invalid", "no_plan", "timeout", got the string "done"'}
unknown_method.json: {exit: 2, message: 'method: expected one of "tms", "tms+ams", "cms", "csh", got the string "magic"'}
unknown_top_key.json: {exit: 2, message: 'planning_time: expected only the keys format, tamp_tether_version, package_versions, scenario, method, seed, status,'}
version_number.json: {exit: 2, message: 'tamp_tether_version: expected a non-empty string, got 1'}
success_without_content.json: {exit: 2, message: 'joint_names: expected a non-empty array of distinct names, got nothing (the key is missing)'}
