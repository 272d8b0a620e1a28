//! `prism view` and `prism bench view` refuse bad arguments with one line and a non-zero
//! exit, before any server starts.

mod common;

use common::assert_refused;

#[test]
fn view_refuses_bad_arguments_in_one_line() {
    assert_refused(&["view", "no-such-file.obj"], "no-such-file.obj: no such file");
    assert_refused(&["view", "no-such-scene"], "not a scene file or a built-in scene");
    assert_refused(&["view", "cornell", "--width", "0"], "--width 0: must be between 16 and 4096");
    assert_refused(&["view", "cornell", "--spp", "0"], "--spp 0");
    assert_refused(&["view", "cornell", "--max-depth", "1000"], "--max-depth 1000");
    assert_refused(
        &["view", "cornell", "--method", "mip"],
        "--method mip: not a method for scenes and meshes",
    );
    assert_refused(&["view", "cornell", "--tf", "ramp"], "--tf: only volumes take a transfer function");
    assert_refused(&["view", "cornell", "--method", "teleport"], "teleport");
    assert_refused(&["view", "cornell", "--host", "not-an-address"], "not-an-address");
    assert_refused(&["bench", "view", "--width", "1"], "--width 1: must be between 16 and 4096");
    assert_refused(&["bench", "view", "--seconds", "0"], "--seconds between 0 and 3600");
}
