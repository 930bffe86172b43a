function ring = vertexAttachments(TR)
  % For each vertex, the (row) indices of the faces that hold it, as a cell array.
  f = TR.f;
  nf = rows(f);
  n = max(f(:));
  [vs, order] = sort(f(:));
  faces = mod(order - 1, nf) + 1;
  counts = accumarray(vs, 1, [n 1]);
  ring = mat2cell(faces', 1, counts');
  ring = ring(:);
end
