"""Light transport onto pixel grids, frames and EXR I/O."""
