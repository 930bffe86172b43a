function TR = TriRep(f, v)
  % bemap's stand-in for MATLAB's TriRep, which GNU Octave lacks: a struct that
  % freeBoundary and vertexAttachments (beside this file) read.
  TR = struct('f', double(f), 'v', double(v));
end
