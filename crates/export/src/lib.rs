//! Drawing sinks: DXF, PDF, SVG and a recording sink.
